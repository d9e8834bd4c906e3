# Motion representation, data sets, the synthetic corpus (no torch), and
# later the model (libtorch) in its own library so torch headers stay out of
# everything that does not need them.
add_library(umf_core
  src/npy.cpp
  src/features.cpp
  src/motion_ops.cpp
  src/datasets.cpp
  src/caption_tags.cpp
  src/physics_check.cpp
  src/wordnet.cpp
)
target_include_directories(umf_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(umf_core PUBLIC umf_retarget nlohmann_json::nlohmann_json Threads::Threads)
