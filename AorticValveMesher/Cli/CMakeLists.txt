# The avm command-line tool (one file per sub-command).
add_executable(avm
  avm_main.c
  avm_cli_util.c
  avm_cli_slicer.c
  cmd_template.c
  cmd_fit.c
  cmd_synth.c
  cmd_demo.c
  cmd_info.c
  cmd_evaluate.c
  cmd_export.c cmd_measure.c demo_fe_steps.c cmd_infer.c demo_infer_step.c
  cmd_surfaces.c
  cmd_batch.c batch_manifest.c batch_plan.c batch_case.c batch_exec.c batch_local.c batch_slurm.c batch_report.c
)
target_compile_definitions(avm PRIVATE AVM_RESOURCES_DIR_DEFAULT="${AVM_RESOURCES_DIR}")
target_compile_options(avm PRIVATE ${AVM_WARNINGS})
find_package(Threads REQUIRED)  # avm infer loads the model while it reads the CT
target_link_libraries(avm PRIVATE avm_logic PkgConfig::CJSON Threads::Threads m)

# 3D Slicer CLI modules: slicer/<command>.xml (SlicerExecutionModel descriptions) are embedded
# into avm as C strings (printed by `avm <command> --xml`), and one wrapper per module,
# bin/slicer-modules/avm-<command>, runs `avm <command> "$@"` (Slicer calls a module by file name).
set(AVM_SLICER_MODULES fit infer export measure)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/slicer/wrapper.sh.in _avm_wrapper_template)
foreach(_m IN LISTS AVM_SLICER_MODULES)
  set(_h ${CMAKE_CURRENT_BINARY_DIR}/slicer/slicer_${_m}_xml.h)
  add_custom_command(OUTPUT ${_h}
    COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/slicer/${_m}.xml -DOUT=${_h} -DNAME=${_m}
            -DVERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/slicer/embed_xml.cmake
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/slicer/${_m}.xml ${CMAKE_CURRENT_SOURCE_DIR}/slicer/embed_xml.cmake
    COMMENT "Embedding the Slicer module description ${_m}.xml")
  target_sources(avm PRIVATE ${_h})
  set(AVM_MODULE ${_m})
  set(AVM_EXECUTABLE "$<TARGET_FILE:avm>")
  string(CONFIGURE "${_avm_wrapper_template}" _wrapper @ONLY)
  file(GENERATE OUTPUT "$<TARGET_FILE_DIR:avm>/slicer-modules/avm-${_m}" CONTENT "${_wrapper}"
       FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()
target_include_directories(avm PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/slicer)
