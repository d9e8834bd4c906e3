# The Python module `umf` (pybind11 extension `_umf` + a thin package), built
# against the system Python so that Blender (same Python 3.11) can import it.
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python the module is built for (Blender's)")
find_package(Python 3 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

set(UMF_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/umf)

pybind11_add_module(_umf
  umf_module.cpp
  scene_binding.cpp
  generator_binding.cpp
  rig_binding.cpp
)
target_link_libraries(_umf PRIVATE umf_model umf_core umf_retarget)
set_target_properties(_umf PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${UMF_PYTHON_PACKAGE_DIR})

# The pure-Python half of the package, copied beside the compiled module.
set(UMF_PYTHON_SOURCES python/umf/__init__.py python/umf/__init__.pyi python/umf/py.typed)
set(UMF_PYTHON_OUTPUTS)
foreach(src ${UMF_PYTHON_SOURCES})
  get_filename_component(name ${src} NAME)
  add_custom_command(OUTPUT ${UMF_PYTHON_PACKAGE_DIR}/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${src} ${UMF_PYTHON_PACKAGE_DIR}/${name}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
  list(APPEND UMF_PYTHON_OUTPUTS ${UMF_PYTHON_PACKAGE_DIR}/${name})
endforeach()
add_custom_target(umf_python_files ALL DEPENDS ${UMF_PYTHON_OUTPUTS})
add_dependencies(_umf umf_python_files)
set(UMF_PYTHON_FILES ${UMF_PYTHON_OUTPUTS} PARENT_SCOPE)
