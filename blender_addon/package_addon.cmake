# Stages umf_blender/ (add-on sources, lib/umf/ with the compiled module, the
# model or a note saying where it lives) and zips it. Run by blender_addon_zip.
file(REMOVE_RECURSE ${STAGE_DIR})
file(MAKE_DIRECTORY ${STAGE_DIR}/umf_blender/lib/umf)
file(GLOB sources ${ADDON_DIR}/*.py ${ADDON_DIR}/*.toml)
file(COPY ${sources} DESTINATION ${STAGE_DIR}/umf_blender)
file(GLOB package_files ${PYTHON_PACKAGE_DIR}/*.py ${PYTHON_PACKAGE_DIR}/*.pyi ${PYTHON_PACKAGE_DIR}/py.typed)
file(COPY ${package_files} ${MODULE_FILE} DESTINATION ${STAGE_DIR}/umf_blender/lib/umf)
# The model is optional at build time: ship it when it exists, else say where to get it.
if(EXISTS ${MODEL_FILE})
  # engine.bundled_model_path() looks for exactly this name.
  configure_file(${MODEL_FILE} ${STAGE_DIR}/umf_blender/models/umf-default.umf COPYONLY)
else()
  file(WRITE ${STAGE_DIR}/umf_blender/lib/MODEL_LOCATION.txt
       "The default model is not bundled in this build.\n"
       "Expected location: ${MODEL_FILE}\n"
       "Set the model path in the add-on preferences (Edit > Preferences > Add-ons > UMF) or $UMF_MODEL.\n")
endif()
file(REMOVE ${ZIP_FILE})
execute_process(COMMAND ${CMAKE_COMMAND} -E tar cf ${ZIP_FILE} --format=zip umf_blender
                WORKING_DIRECTORY ${STAGE_DIR} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "zipping the add-on failed: ${rc}")
endif()
