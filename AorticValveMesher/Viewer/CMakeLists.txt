# avm-viewer: the host application. It loads libavm_logic at run time through the plugin
# entry point (avm_plugin.h) and never links it; the widgets come from Widgets/.
if(NOT AVM_HAVE_GUI)
  return()
endif()
set(CMAKE_AUTOMOC ON)
add_library(avm_viewer_core STATIC PluginLoader.cxx FitWorker.cxx FeExportWorker.cxx SegmentationWorker.cxx
  ViewerScene.cxx MainWindow.cxx
  Panels/InputsPanel.cxx Panels/AnnotationPanel.cxx Panels/FittingPanel.cxx Panels/InferencePanel.cxx
  Panels/ExportPanel.cxx)
target_include_directories(avm_viewer_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/Panels)
target_compile_options(avm_viewer_core PRIVATE ${AVM_WARNINGS})
target_compile_definitions(avm_viewer_core PUBLIC
  AVM_LOGIC_MODULE_PATH="$<TARGET_FILE:avm_logic>"
  AVM_RESOURCES_DIR="${AVM_RESOURCES_DIR}")
target_link_libraries(avm_viewer_core PUBLIC avm_widgets VTK::IOImage VTK::FiltersCore)
add_dependencies(avm_viewer_core avm_logic)
add_executable(avm-viewer main.cxx)
target_compile_options(avm-viewer PRIVATE ${AVM_WARNINGS})
target_link_libraries(avm-viewer PRIVATE avm_viewer_core)
