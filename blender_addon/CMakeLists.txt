# umf_blender.zip: the add-on package with the compiled `umf` module under
# umf_blender/lib/umf/, installable with Blender's "Install add-on from file".
file(GLOB UMF_ADDON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/umf_blender/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/umf_blender/*.toml)
set(UMF_ADDON_ZIP ${CMAKE_BINARY_DIR}/umf_blender.zip)
set(UMF_DEFAULT_MODEL_FILE ${PROJECT_SOURCE_DIR}/samples/models/umf-default.umf)
# The model is bundled when it exists (re-run CMake after it first appears).
set(UMF_ADDON_MODEL_DEPENDS)
if(EXISTS ${UMF_DEFAULT_MODEL_FILE})
  set(UMF_ADDON_MODEL_DEPENDS ${UMF_DEFAULT_MODEL_FILE})
endif()
add_custom_command(OUTPUT ${UMF_ADDON_ZIP}
  COMMAND ${CMAKE_COMMAND}
          -DADDON_DIR=${CMAKE_CURRENT_SOURCE_DIR}/umf_blender
          -DPYTHON_PACKAGE_DIR=${CMAKE_BINARY_DIR}/python/umf
          -DMODULE_FILE=$<TARGET_FILE:_umf>
          -DMODEL_FILE=${UMF_DEFAULT_MODEL_FILE}
          -DSTAGE_DIR=${CMAKE_CURRENT_BINARY_DIR}/stage
          -DZIP_FILE=${UMF_ADDON_ZIP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/package_addon.cmake
  DEPENDS ${UMF_ADDON_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/package_addon.cmake _umf ${UMF_PYTHON_FILES}
          ${UMF_ADDON_MODEL_DEPENDS}
  COMMENT "Packaging the Blender add-on ${UMF_ADDON_ZIP}")
add_custom_target(blender_addon_zip ALL DEPENDS ${UMF_ADDON_ZIP})
