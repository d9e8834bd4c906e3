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
add_test(NAME pytest_cli_generate
  COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_cli_generate.py)
set_tests_properties(pytest_cli_generate PROPERTIES ENVIRONMENT "UMF_BIN=$<TARGET_FILE:umf>" TIMEOUT 900)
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
