# One GoogleTest binary per subsystem; ctest runs them all.
include(GoogleTest)

function(umf_test name)
  add_executable(${name} cpp/${name}.cpp)
  target_link_libraries(${name} PRIVATE umf_core umf_retarget GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    UMF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    UMF_FIXTURES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
    UMF_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

umf_test(test_representation)
umf_test(test_physics_check)
umf_test(test_wordnet)
