# libFuzzer harnesses (AVM_FUZZ=ON, clang only). Built, never run by ctest: run them with
# Testing/Fuzz/run_fuzzers.sh [seconds] (see README.md).
function(avm_add_fuzzer name)
  add_executable(${name} ${name}.c)
  target_compile_options(${name} PRIVATE ${AVM_WARNINGS} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE avm_logic)
  # Link with clang++: the logic library holds C++ (VTK bridges) instrumented by UBSan, whose
  # C++ runtime (vptr checks) the C driver does not pull in.
  set_target_properties(${name} PROPERTIES LINKER_LANGUAGE CXX)
  # Harnesses that need the shipped resources (template, model files) find them here.
  target_compile_definitions(${name} PRIVATE AVM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endfunction()
avm_add_fuzzer(fuzz_markups)
avm_add_fuzzer(fuzz_surface)
avm_add_fuzzer(fuzz_quadmesh)
avm_add_fuzzer(fuzz_volume)
avm_add_fuzzer(fuzz_case)
avm_add_fuzzer(fuzz_model_meta)
# The avm batch manifest parser lives in the CLI; its source is compiled into the harness.
avm_add_fuzzer(fuzz_batch_manifest)
target_sources(fuzz_batch_manifest PRIVATE ${CMAKE_SOURCE_DIR}/AorticValveMesher/Cli/batch_manifest.c)
target_include_directories(fuzz_batch_manifest PRIVATE ${CMAKE_SOURCE_DIR}/AorticValveMesher/Cli)
