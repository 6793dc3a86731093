# The avm command-line tool (one file per sub-command).
add_executable(avm
  avm_main.c
  avm_cli_util.c
  cmd_template.c
  cmd_fit.c
  cmd_synth.c
  cmd_demo.c
  cmd_info.c
  cmd_evaluate.c
  cmd_export.c cmd_measure.c demo_fe_steps.c cmd_infer.c demo_infer_step.c
)
target_compile_definitions(avm PRIVATE AVM_RESOURCES_DIR_DEFAULT="${AVM_RESOURCES_DIR}")
target_compile_options(avm PRIVATE ${AVM_WARNINGS})
target_link_libraries(avm PRIVATE avm_logic m)
