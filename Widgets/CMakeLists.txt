# Qt5 + VTK widgets: annotation (boundary curves, landmarks), slice views, live fit view.
# They see the logic library only through its public headers and the plugin table
# (avm_plugin.h); nothing here links avm_logic, and Logic never includes anything from here.
find_package(Qt5 COMPONENTS Widgets QUIET)
find_package(VTK QUIET COMPONENTS GUISupportQt RenderingOpenGL2 RenderingCore RenderingAnnotation
  RenderingFreeType InteractionStyle InteractionWidgets FiltersCore FiltersSources IOImage
  CommonColor ImagingCore)
if(NOT Qt5_FOUND OR NOT TARGET VTK::GUISupportQt)
  message(STATUS "AorticValveMesher: Qt5 or VTK::GUISupportQt not found; the viewer and widgets are not built")
  set(AVM_HAVE_GUI OFF CACHE INTERNAL "")
  return()
endif()
set(AVM_HAVE_GUI ON CACHE INTERNAL "")
set(CMAKE_AUTOMOC ON)
add_library(avm_widgets STATIC
  AvmVtkConvert.cxx
  AnnotationModel.cxx
  CollapsibleSection.cxx
  CurveAnnotationWidget.cxx
  LandmarkPlacementWidget.cxx
  SliceView.cxx
  LiveFitView.cxx
)
target_include_directories(avm_widgets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${AVM_SOURCE_DIR}/Logic/include)
target_compile_options(avm_widgets PRIVATE ${AVM_WARNINGS})
target_link_libraries(avm_widgets PUBLIC Qt5::Widgets
  VTK::GUISupportQt VTK::RenderingOpenGL2 VTK::RenderingCore VTK::RenderingAnnotation VTK::RenderingFreeType
  VTK::InteractionStyle VTK::InteractionWidgets VTK::FiltersCore VTK::FiltersSources VTK::IOImage
  VTK::CommonColor VTK::ImagingCore VTK::CommonDataModel VTK::FiltersGeneral)
vtk_module_autoinit(TARGETS avm_widgets MODULES ${VTK_LIBRARIES})
