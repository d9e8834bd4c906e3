# libFuzzer targets for every reader of untrusted files, built with clang and
# AddressSanitizer + UndefinedBehaviorSanitizer (the whole project's motion
# libraries are instrumented: configure with -DUMF_FUZZ=ON and clang).
# scripts/fuzz.sh builds them, writes the seeds and runs each target.
set(UMF_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
foreach(target tensor_file npy bvh scene_json rig_json)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE umf_core umf_retarget)
  target_compile_options(fuzz_${target} PRIVATE ${UMF_FUZZ_FLAGS})
  target_link_options(fuzz_${target} PRIVATE ${UMF_FUZZ_FLAGS})
endforeach()
# The seed writer is a plain program (instrumented libraries, no fuzzer main).
add_executable(fuzz_seeds fuzz_seeds.cpp)
target_link_libraries(fuzz_seeds PRIVATE umf_core umf_retarget)
target_link_options(fuzz_seeds PRIVATE -fsanitize=address,undefined)
