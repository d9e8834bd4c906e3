cmake_minimum_required(VERSION 3.20)
project(umf VERSION 0.1.0 LANGUAGES CXX)

# Unified Motion Flow for Blender: text -> motion for N people on the CPU.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(UMF_BUILD_TESTS "Build the GoogleTest suite" ON)
# The fuzz build (clang): the torch-free motion libraries instrumented with
# libFuzzer, ASan and UBSan, and the fuzz targets of tests/fuzz; nothing else.
option(UMF_FUZZ "Build only the fuzz targets (clang, sanitizers)" OFF)

find_package(glm REQUIRED)
find_package(assimp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

if(UMF_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(retarget)
  add_subdirectory(core)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(retarget)
add_subdirectory(core)
add_subdirectory(samples)
add_subdirectory(bindings)
add_subdirectory(blender_addon)

if(UMF_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
