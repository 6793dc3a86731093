# GUI tests: the real avm-viewer window driven by QTest mouse/keyboard events under Xvfb.
if(NOT AVM_HAVE_GUI)
  return()
endif()
find_package(Qt5 COMPONENTS Test REQUIRED)
find_program(AVM_XVFB_RUN xvfb-run)
set(CMAKE_AUTOMOC ON)
# A deliberately mismatched module: exports avm_plugin_entry but implements interface 999.
add_library(avm_fake_module_v999 SHARED fake_module_v999.c)
target_include_directories(avm_fake_module_v999 PRIVATE ${AVM_SOURCE_DIR}/Logic/include)
target_compile_options(avm_fake_module_v999 PRIVATE ${AVM_WARNINGS})
set(AVM_GUI_SHOTS ${CMAKE_BINARY_DIR}/Testing/screenshots)
add_library(avm_gui_test_util STATIC GuiTestUtil.cxx)
target_link_libraries(avm_gui_test_util PUBLIC avm_viewer_core Qt5::Test)
target_compile_options(avm_gui_test_util PRIVATE ${AVM_WARNINGS})
target_compile_definitions(avm_gui_test_util PUBLIC
  AVM_CLI_PATH="$<TARGET_FILE:avm>"
  AVM_VIEWER_PATH="$<TARGET_FILE:avm-viewer>"
  AVM_FAKE_MODULE_PATH="$<TARGET_FILE:avm_fake_module_v999>"
  AVM_GUI_SHOTS_DIR="${AVM_GUI_SHOTS}")
foreach(t test_plugin_loader test_viewer_gui test_viewer_autosave test_viewer_infer test_viewer_export
    test_viewer_segmentation)
  add_executable(${t} ${t}.cxx)
  target_link_libraries(${t} PRIVATE avm_gui_test_util)
  target_compile_options(${t} PRIVATE ${AVM_WARNINGS})
  add_dependencies(${t} avm avm-viewer avm_fake_module_v999)
  add_test(NAME ${t} COMMAND ${AVM_XVFB_RUN} -a -s "-screen 0 1600x1000x24" $<TARGET_FILE:${t}>)
  set_tests_properties(${t} PROPERTIES TIMEOUT 120 LABELS gui)
endforeach()
# Its fit takes 33 s alone and 37 s beside the heavy tests of a parallel ctest (2 cores): 120 s was
# too close once, so it gets more room; its own timing assertions are unchanged.
set_tests_properties(test_viewer_gui PROPERTIES TIMEOUT 300)
# test_viewer_infer loads the network models and localises three CTs (one 200 mm wide); about 40 s
# idle, but 95 s at load 15 on 2 cores, so it gets the same room.
set_tests_properties(test_viewer_infer PROPERTIES TIMEOUT 300)
# test_viewer_gui asserts the live fit's behaviour (redrawn during the fit from frames the worker
# prepared, longest event-loop gap < 1 s, median < 50 ms, Cancel < 1 s) and prints the fitted
# mesh's quality against the fitting issue's bars; the measured figures against the issue's
# 100 ms bar are in Testing/Benchmarks/results/viewer.md. It keeps the clicked annotations (and
# the dense paths the fit receives) in <build>/Testing/viewer_gui_annotations. test_viewer_infer
# needs the shipped model (Resources/Models/avm_unetdisp.onnx). test_viewer_export checks the
# Export section's FE export (layers and thickness controls, worker thread, failures).
# test_viewer_segmentation: Open segmentation... on the label map of `avm synth --seed 3` (three
# extractions of a few seconds of CPU each, with the failure cases).
