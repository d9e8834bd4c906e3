# Skeletons, kinematics, rotation solving, BVH and Assimp I/O. No torch here.
add_library(umf_retarget
  src/skeleton.cpp
  src/kinematics.cpp
  src/foot_lock.cpp
  src/body_capsules.cpp
  src/agent_separation.cpp
  src/striped_threads.cpp
  src/bvh.cpp
  src/atomic_file.cpp
  src/json_limits.cpp
  src/scene.cpp
  src/rig.cpp
  src/export.cpp
  src/rig_io.cpp
  src/bone_map.cpp
  src/retarget.cpp
  src/fbx.cpp
  src/gltf.cpp
)
target_include_directories(umf_retarget PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# OpenMP (libgomp, the pool libtorch uses too) for run_striped's threads.
find_package(OpenMP REQUIRED)
target_link_libraries(umf_retarget PUBLIC glm::glm nlohmann_json::nlohmann_json PRIVATE assimp::assimp OpenMP::OpenMP_CXX)
target_compile_definitions(umf_retarget PUBLIC GLM_ENABLE_EXPERIMENTAL)
# Square roots of whole vectors: sqrt never sets errno there (its arguments
# are sums of squares), and the errno check would keep it one lane at a time.
set_source_files_properties(src/agent_separation.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
