# The logic library: C11 core, thin C++17 bridges to VTK and Ceres. No Qt here.
set(AVM_LOGIC_C_SOURCES
  src/avm_core.c
  src/avm_fileutil.c
  src/avm_geometry.c
  src/avm_volume.c
  src/avm_markups.c
  src/avm_valve_shape.c
  src/avm_template.c
  src/avm_synth.c
  src/avm_synth_ct.c
  src/avm_synth_surface.c
  src/avm_fit.c src/avm_fit_params.c src/avm_fit_targets.c src/avm_fit_curves.c src/avm_fit_lines.c
  src/avm_bvh.c src/avm_evaluate.c src/avm_evaluate_quality.c src/avm_evaluate_json.c
  src/avm_plugin.c
  src/avm_infer.c src/avm_gcn.c src/avm_safetensors.c
  src/avm_vtk_legacy.c src/avm_ply.c
  src/avm_fe_mesh.c src/avm_fe_normals.c src/avm_fe_inp.c src/avm_fe_feb.c src/avm_measure.c src/avm_measure_json.c
)
set(AVM_LOGIC_CXX_SOURCES
  src/vtk_surface_io.cxx
  src/vtk_quadmesh_io.cxx
  src/vtk_legacy_io.cxx
  src/vtk_volume_io.cxx
  src/vtk_mesh_quality.cxx
  src/vtk_triangulate.cxx
  src/vtk_fe_io.cxx
  src/ceres_fit_bridge.cxx
  src/opencv_dnn_bridge.cxx
)
# OpenCV dnn runs the ONNX networks. Only its core and dnn libraries (Debian libopencv-dnn-dev):
# libopencv-dev, which carries OpenCVConfig.cmake, pulls in all of OpenCV (GUI, video, contrib).
find_path(AVM_OPENCV_INCLUDE_DIR opencv2/dnn.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(AVM_OPENCV_DNN_LIBRARY opencv_dnn REQUIRED)
find_library(AVM_OPENCV_CORE_LIBRARY opencv_core REQUIRED)
add_library(avm_logic SHARED ${AVM_LOGIC_C_SOURCES} ${AVM_LOGIC_CXX_SOURCES})
# UNet-GCN's graph kernels: fused multiply-adds (ISO C mode leaves a * b + c unfused otherwise).
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/avm_gcn.c PROPERTIES COMPILE_OPTIONS "-ffp-contract=fast")
endif()
target_include_directories(avm_logic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_include_directories(avm_logic SYSTEM PRIVATE ${AVM_OPENCV_INCLUDE_DIR})
target_compile_options(avm_logic PRIVATE ${AVM_WARNINGS})
set_target_properties(avm_logic PROPERTIES C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(avm_logic PRIVATE ZLIB::ZLIB
  VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel VTK::CommonTransforms
  VTK::IOCore VTK::IOGeometry VTK::IOPLY VTK::IOLegacy VTK::IOXML VTK::IOImage
  VTK::FiltersCore VTK::FiltersGeneral VTK::FiltersGeometry VTK::FiltersVerdict VTK::FiltersModeling
  VTK::ImagingCore VTK::ImagingGeneral
  Ceres::ceres PkgConfig::CJSON PkgConfig::LZ4 PkgConfig::LZMA ${AVM_OPENCV_DNN_LIBRARY} ${AVM_OPENCV_CORE_LIBRARY} m)
