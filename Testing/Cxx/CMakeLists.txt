# One C program per tested unit; each is a ctest test. AVM_TEST_DATA points at Testing/Data.
function(avm_add_c_test name)
  add_executable(${name} ${name}.c)
  target_compile_options(${name} PRIVATE ${AVM_WARNINGS})
  target_compile_definitions(${name} PRIVATE AVM_TEST_DATA="${AVM_SOURCE_DIR}/Testing/Data"
    AVM_RESOURCES_DIR="${AVM_RESOURCES_DIR}" AVM_BINARY="$<TARGET_FILE:avm>")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${AVM_SOURCE_DIR}/Logic/src)
  target_link_libraries(${name} PRIVATE avm_logic m)
  add_test(NAME ${name} COMMAND ${name})
endfunction()

avm_add_c_test(test_core)
avm_add_c_test(test_template)
avm_add_c_test(test_markups)
avm_add_c_test(test_evaluate)
target_link_libraries(test_evaluate PRIVATE PkgConfig::CJSON)
avm_add_c_test(test_evaluate_cli)
target_link_libraries(test_evaluate_cli PRIVATE PkgConfig::CJSON)
add_dependencies(test_evaluate_cli avm)
