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
umf_test(test_agent_separation)
umf_test(test_wordnet)
umf_test(test_tensor_file)
umf_test(test_motion_quality)
umf_test(test_scene)
umf_test(test_datasets)
target_link_libraries(test_datasets PRIVATE GTest::gmock)

# Model tests (libtorch).
function(umf_model_test name)
  umf_test(${name})
  target_link_libraries(${name} PRIVATE umf_model)
endfunction()

umf_model_test(test_model_math)
umf_model_test(test_model_modules)
umf_model_test(test_model_file)
umf_model_test(test_trainer)
umf_model_test(test_model_bench)
umf_model_test(test_eval)
target_link_libraries(test_eval PRIVATE umf_eval)

# The real CLI end to end, driven by pytest with the system Python (the one
# Blender uses).
add_test(NAME pytest_cli_data
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_cli_data.py)
set_tests_properties(pytest_cli_data PROPERTIES ENVIRONMENT "UMF_BIN=$<TARGET_FILE:umf>" TIMEOUT 900)
umf_test(test_bvh)
target_link_libraries(test_bvh PRIVATE GTest::gmock)
# A CMU clip written by `umf data bvh` opens in Blender's own BVH importer (only where Blender is installed).
find_program(UMF_BLENDER blender)
if(UMF_BLENDER AND EXISTS /usr/share/assimp/models/BVH/01_01.bvh)
  add_test(NAME bvh_write_cmu COMMAND umf data bvh --clip /usr/share/assimp/models/BVH/01_01.bvh --fps 30 --out ${CMAKE_CURRENT_BINARY_DIR}/cmu_01_01.bvh --positions-json ${CMAKE_CURRENT_BINARY_DIR}/cmu_01_01.json)
  set_tests_properties(bvh_write_cmu PROPERTIES FIXTURES_SETUP cmu_bvh)
  add_test(NAME blender_bvh_import COMMAND ${UMF_BLENDER} -b --factory-startup --python-exit-code 1 -P ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_bvh_in_blender.py -- ${CMAKE_CURRENT_BINARY_DIR}/cmu_01_01.bvh ${CMAKE_CURRENT_BINARY_DIR}/cmu_01_01.json)
  set_tests_properties(blender_bvh_import PROPERTIES FIXTURES_REQUIRED cmu_bvh TIMEOUT 300)
  # A clip of the synthetic corpus, written as BVH and opened in Blender too.
  add_test(NAME corpus_clip_bvh COMMAND sh -c "$<TARGET_FILE:umf> data synth --out ${CMAKE_CURRENT_BINARY_DIR}/blender_corpus --seed 9 --singles 3 --pairs 0 --groups 0 --threads 1 && $<TARGET_FILE:umf> data bvh --clip ${CMAKE_CURRENT_BINARY_DIR}/blender_corpus/humanml3d/new_joints/000000.npy --out ${CMAKE_CURRENT_BINARY_DIR}/corpus_000000.bvh --positions-json ${CMAKE_CURRENT_BINARY_DIR}/corpus_000000.json")
  set_tests_properties(corpus_clip_bvh PROPERTIES FIXTURES_SETUP corpus_bvh)
  add_test(NAME blender_corpus_bvh_import COMMAND ${UMF_BLENDER} -b --factory-startup --python-exit-code 1 -P ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_bvh_in_blender.py -- ${CMAKE_CURRENT_BINARY_DIR}/corpus_000000.bvh ${CMAKE_CURRENT_BINARY_DIR}/corpus_000000.json)
  set_tests_properties(blender_corpus_bvh_import PROPERTIES FIXTURES_REQUIRED corpus_bvh TIMEOUT 300)
endif()
umf_test(test_choreography)
add_test(NAME pytest_cli_eval
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_cli_eval.py)
set_tests_properties(pytest_cli_eval PROPERTIES ENVIRONMENT "UMF_BIN=$<TARGET_FILE:umf>" TIMEOUT 900)
add_test(NAME pytest_cli_generate
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_cli_generate.py)
set_tests_properties(pytest_cli_generate PROPERTIES ENVIRONMENT "UMF_BIN=$<TARGET_FILE:umf>" TIMEOUT 900)
# The detectors of samples/motion_check.py on motions whose answer is known.
add_test(NAME pytest_motion_check
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_motion_check.py)
set_tests_properties(pytest_motion_check PROPERTIES TIMEOUT 300)
# The measures of samples/prompt_checks.py on motions whose answer is known.
add_test(NAME pytest_prompt_checks
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_prompt_checks.py)
set_tests_properties(pytest_prompt_checks PROPERTIES TIMEOUT 300)
add_test(NAME pytest_cli_train
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_cli_train.py)
set_tests_properties(pytest_cli_train PROPERTIES ENVIRONMENT "UMF_BIN=$<TARGET_FILE:umf>" TIMEOUT 900)
# --- export (FBX, glTF) ---
# The FBX and glTF writers, re-imported with Assimp; then the same kind of
# files opened in Blender's own FBX and glTF importers.
umf_test(test_export)
target_link_libraries(test_export PRIVATE assimp::assimp)
add_executable(export_fixture cpp/export_fixture.cpp)
target_link_libraries(export_fixture PRIVATE umf_retarget)
if(UMF_BLENDER)
  set(UMF_EXPORT_DIR ${CMAKE_CURRENT_BINARY_DIR}/export_fixture)
  add_test(NAME export_fixture_files COMMAND export_fixture ${UMF_EXPORT_DIR})
  set_tests_properties(export_fixture_files PROPERTIES FIXTURES_SETUP export_files)
  add_test(NAME blender_export_import COMMAND ${UMF_BLENDER} -b --factory-startup --python-exit-code 1 -P ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_export_in_blender.py -- ${UMF_EXPORT_DIR}/expected.json ${UMF_EXPORT_DIR}/scene.fbx ${UMF_EXPORT_DIR}/scene_zup.fbx ${UMF_EXPORT_DIR}/scene_cm.fbx ${UMF_EXPORT_DIR}/scene.glb ${UMF_EXPORT_DIR}/scene.gltf)
  set_tests_properties(blender_export_import PROPERTIES FIXTURES_REQUIRED export_files TIMEOUT 600)
endif()
# --- retarget (rigs, bone maps) ---
umf_test(test_retarget)
if(UMF_BLENDER)
  # Blender's human metarig as rig JSON and FBX, then the Metarig tests on it.
  set(UMF_METARIG_DIR ${CMAKE_CURRENT_BINARY_DIR}/metarig)
  add_test(NAME blender_export_metarig
    COMMAND ${UMF_BLENDER} -b --factory-startup --python-exit-code 1
            -P ${CMAKE_CURRENT_SOURCE_DIR}/blender/export_metarig.py -- ${UMF_METARIG_DIR})
  set_tests_properties(blender_export_metarig PROPERTIES FIXTURES_SETUP metarig TIMEOUT 600)
  add_test(NAME retarget_metarig COMMAND test_retarget --gtest_filter=Metarig.*)
  set_tests_properties(retarget_metarig PROPERTIES FIXTURES_REQUIRED metarig
    ENVIRONMENT "UMF_METARIG_DIR=${UMF_METARIG_DIR}" SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]" TIMEOUT 300)
endif()
# --- rotation solving, foot locking ---
umf_test(test_solve)
# --- export through the CLI (generate/export to BVH, FBX, glTF; retarget) ---
add_test(NAME pytest_cli_export
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_cli_export.py)
set_tests_properties(pytest_cli_export PROPERTIES ENVIRONMENT "UMF_BIN=$<TARGET_FILE:umf>" TIMEOUT 900)
# --- Python module and Blender add-on ---
# A tiny model trained once (about a minute), then the `umf` module's pytest
# and the add-on in real headless Blender against it.
set(UMF_ADDON_TEST_DIR ${CMAKE_CURRENT_BINARY_DIR}/addon_tests)
set(UMF_TINY_MODEL ${UMF_ADDON_TEST_DIR}/tiny.umf)
add_test(NAME addon_tiny_model
  COMMAND sh -c "rm -rf '${UMF_ADDON_TEST_DIR}' && mkdir -p '${UMF_ADDON_TEST_DIR}' && \
$<TARGET_FILE:umf> data synth --out '${UMF_ADDON_TEST_DIR}/corpus' --seed 3 --singles 80 --pairs 40 --groups 4 && \
$<TARGET_FILE:umf> train --data '${UMF_ADDON_TEST_DIR}/corpus' --work '${UMF_ADDON_TEST_DIR}/train' --out '${UMF_TINY_MODEL}' \
--config '${CMAKE_CURRENT_SOURCE_DIR}/fixtures/tiny_model_config.json' --vae-steps 30 --pflow-steps 30 --sflow-steps 30 \
--vae-batch 8 --flow-batch 8 --threads 1 --quiet")
set_tests_properties(addon_tiny_model PROPERTIES FIXTURES_SETUP umf_tiny_model TIMEOUT 1800)
add_test(NAME pytest_bindings
  COMMAND /usr/bin/python3 -B -m pytest -q -p no:cacheprovider -rA ${CMAKE_CURRENT_SOURCE_DIR}/python/test_bindings.py)
set_tests_properties(pytest_bindings PROPERTIES FIXTURES_REQUIRED umf_tiny_model TIMEOUT 900
  ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;UMF_TEST_MODEL=${UMF_TINY_MODEL};UMF_BIN=$<TARGET_FILE:umf>;PYTHONDONTWRITEBYTECODE=1")
if(UMF_BLENDER)
  set(UMF_BLENDER_RUN ${UMF_BLENDER} -b --factory-startup --python-exit-code 1)
  # The add-on's modules straight from the source tree, the module from the build.
  set(UMF_ADDON_ENV "UMF_MODEL=${UMF_TINY_MODEL};UMF_PYTHON_PATH=${CMAKE_BINARY_DIR}/python;UMF_BIN=$<TARGET_FILE:umf>")
  # Installed from the zip into a private user-scripts folder, as a user would.
  add_test(NAME blender_addon_zip_install
    COMMAND ${UMF_BLENDER_RUN} -P ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_addon_install.py --
            ${CMAKE_BINARY_DIR}/umf_blender.zip ${UMF_TINY_MODEL})
  set_tests_properties(blender_addon_zip_install PROPERTIES FIXTURES_REQUIRED umf_tiny_model TIMEOUT 900
    ENVIRONMENT "BLENDER_USER_SCRIPTS=${UMF_ADDON_TEST_DIR}/user_scripts;BLENDER_USER_CONFIG=${UMF_ADDON_TEST_DIR}/user_config")
  foreach(name generate export retarget)
    add_test(NAME blender_addon_${name}
      COMMAND ${UMF_BLENDER_RUN} -P ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_addon_${name}.py --
              ${PROJECT_SOURCE_DIR}/blender_addon ${UMF_ADDON_TEST_DIR}/${name})
    set_tests_properties(blender_addon_${name} PROPERTIES FIXTURES_REQUIRED umf_tiny_model TIMEOUT 900
      ENVIRONMENT "${UMF_ADDON_ENV}")
  endforeach()
  add_test(NAME blender_batch_script
    COMMAND /usr/bin/python3 -B ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_batch_script.py ${UMF_BLENDER}
            ${PROJECT_SOURCE_DIR}/samples/blender_batch.py ${UMF_TINY_MODEL} ${UMF_ADDON_TEST_DIR}/batch)
  set_tests_properties(blender_batch_script PROPERTIES FIXTURES_REQUIRED umf_tiny_model TIMEOUT 1200
    ENVIRONMENT "UMF_PYTHON_PATH=${CMAKE_BINARY_DIR}/python")
endif()
