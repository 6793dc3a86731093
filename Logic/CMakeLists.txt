# The logic library: C11 core, thin C++17 bridges to VTK and Ceres. No Qt here.
# Sources grouped by area (README "Architecture"); each area's private header sits beside its
# sources. Areas depend downwards: core <- io, template <- synth, fit, evaluate, fe, infer <- plugin.
set(AVM_LOGIC_AREAS core io template synth fit evaluate fe infer surfaces plugin)
set(AVM_LOGIC_C_SOURCES
  src/core/avm_core.c src/core/avm_fileutil.c src/core/avm_geometry.c src/core/avm_volume.c
  src/core/avm_bvh.c src/core/avm_closest_point.c src/core/avm_quad_metrics.c src/core/avm_parallel.c
  src/io/avm_markups.c src/io/avm_markups_write.c src/io/avm_vtk_legacy.c src/io/avm_ply.c
  src/template/avm_valve_shape.c src/template/avm_template.c
  src/synth/avm_synth_rng.c src/synth/avm_synth_options.c src/synth/avm_synth_frame.c src/synth/avm_synth_family2.c src/synth/avm_synth_geometry.c
  src/synth/avm_synth_component.c src/synth/avm_synth_sampling.c src/synth/avm_synth_triangulate.c
  src/synth/avm_synth_surface.c src/synth/avm_synth_curves.c src/synth/avm_synth_segmesh.c src/synth/avm_synth_sheet.c
  src/synth/avm_synth_raster.c src/synth/avm_synth_ct2.c src/synth/avm_synth_filter.c
  src/synth/avm_synth_params.c src/synth/avm_synth_params2.c src/synth/avm_synth_measures.c src/synth/avm_synth_measures2.c
  src/synth/avm_synth_ct.c src/synth/avm_synth_truth.c src/synth/avm_synth_truth2.c src/synth/avm_synth.c
  src/fit/avm_fit.c src/fit/avm_fit_params.c src/fit/avm_fit_targets.c src/fit/avm_fit_canonical.c src/fit/avm_fit_polyline.c
  src/fit/avm_fit_drawn.c src/fit/avm_fit_anchors.c src/fit/avm_fit_partners.c
  src/fit/avm_fit_lines.c src/fit/avm_fit_state.c src/fit/avm_fit_adapt.c src/fit/avm_fit_quality.c src/fit/avm_fit_reach.c src/fit/avm_fit_projection.c src/fit/avm_fit_barrier.c src/fit/avm_fit_barrier_accept.c src/fit/avm_fit_barrier_move.c src/fit/avm_fit_untangle.c src/fit/avm_fit_slide.c
  src/fit/avm_fit_place.c src/fit/avm_fit_place_wall.c src/fit/avm_fit_place_chart.c
  src/fit/avm_fit_guard.c
  src/evaluate/avm_evaluate.c src/evaluate/avm_evaluate_quality.c src/evaluate/avm_evaluate_json.c
  src/evaluate/avm_measure.c src/evaluate/avm_measure_leaflets.c src/evaluate/avm_measure_json.c
  src/fe/avm_fe_mesh.c src/fe/avm_fe_offset.c src/fe/avm_fe_normals.c src/fe/avm_fe_blend.c src/fe/avm_fe_untangle.c
  src/fe/avm_fe_jacobian.c src/fe/avm_fe_inp.c src/fe/avm_fe_feb.c
  src/fe/avm_fe_attach.c src/fe/avm_fe_axes.c src/fe/avm_fe_directors.c
  src/infer/avm_infer.c src/infer/avm_infer_domain.c src/infer/avm_infer_choose.c src/infer/avm_infer_frame.c src/infer/avm_localise.c src/infer/avm_resample.c src/infer/avm_gcn.c src/infer/avm_gcn_kernels.c
  src/infer/avm_safetensors.c src/infer/avm_refine.c
  src/surfaces/avm_segmentation.c src/surfaces/avm_seg_nrrd.c src/surfaces/avm_surfaces.c
  src/surfaces/avm_surfaces_sheet.c src/surfaces/avm_surfaces_planes.c src/surfaces/avm_surfaces_lumen.c
  src/plugin/avm_plugin.c
)
# The C++17 bridges, named by area: VTK (io, evaluate, fe, synth), Ceres (fit, the infer area's refinement),
# OpenCV dnn (infer).
set(AVM_LOGIC_CXX_SOURCES
  src/io/avm_io_surface.cxx src/io/avm_io_quadmesh.cxx src/io/avm_io_legacy.cxx src/io/avm_io_volume.cxx
  src/io/avm_io_nifti.cxx src/io/avm_io_nrrd.cxx src/io/avm_io_metaimage.cxx src/io/avm_io_dicom.cxx src/io/avm_io_xml_check.cxx
  src/evaluate/avm_quality_vtk.cxx
  src/synth/avm_synth_delaunay.cxx src/synth/avm_synth_segmesh_vtk.cxx
  src/fe/avm_fe_vtk.cxx
  src/fit/avm_fit_ceres.cxx src/fit/avm_fit_ceres_affine.cxx src/fit/avm_fit_ceres_terms.cxx src/fit/avm_fit_place_solve.cxx
  src/infer/avm_infer_dnn.cxx src/infer/avm_refine_ceres.cxx
  src/surfaces/avm_surfaces_vtk.cxx
)
set(AVM_LOGIC_PRIVATE_INCLUDE_DIRS)
foreach(area ${AVM_LOGIC_AREAS})
  list(APPEND AVM_LOGIC_PRIVATE_INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/src/${area})
endforeach()
set(AVM_LOGIC_PRIVATE_INCLUDE_DIRS ${AVM_LOGIC_PRIVATE_INCLUDE_DIRS} PARENT_SCOPE)
# OpenCV dnn runs the ONNX networks. Only its core and dnn libraries (Debian libopencv-dnn-dev):
# libopencv-dev, which carries OpenCVConfig.cmake, pulls in all of OpenCV (GUI, video, contrib).
find_path(AVM_OPENCV_INCLUDE_DIR opencv2/dnn.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(AVM_OPENCV_DNN_LIBRARY opencv_dnn REQUIRED)
find_library(AVM_OPENCV_CORE_LIBRARY opencv_core REQUIRED)
# Every source is compiled once, into an OBJECT library: the shared library is made of these
# objects, and the unit tests that check private functions (avm_add_c_test(... PRIVATE_API))
# link the same objects directly, so they reach every symbol without compiling a source twice.
add_library(avm_logic_objects OBJECT ${AVM_LOGIC_C_SOURCES} ${AVM_LOGIC_CXX_SOURCES})
# UNet-GCN's numeric kernels, and only they: fused multiply-adds (ISO C mode leaves a * b + c unfused otherwise).
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/infer/avm_gcn_kernels.c PROPERTIES COMPILE_OPTIONS "-ffp-contract=fast")
endif()
target_include_directories(avm_logic_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${AVM_LOGIC_PRIVATE_INCLUDE_DIRS})
target_include_directories(avm_logic_objects SYSTEM PRIVATE ${AVM_OPENCV_INCLUDE_DIR})
target_compile_options(avm_logic_objects PRIVATE ${AVM_WARNINGS})
set_target_properties(avm_logic_objects PROPERTIES POSITION_INDEPENDENT_CODE ON
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
# The objects' dependencies, for whatever links them (the shared library, the tests).
find_package(Threads REQUIRED)  # core/avm_parallel.c
target_link_libraries(avm_logic_objects PUBLIC ZLIB::ZLIB Threads::Threads
  VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel VTK::CommonTransforms
  VTK::IOCore VTK::IOGeometry VTK::IOPLY VTK::IOLegacy VTK::IOXML VTK::IOImage VTK::DICOMParser
  VTK::FiltersCore VTK::FiltersGeneral VTK::FiltersGeometry VTK::FiltersVerdict VTK::FiltersModeling
  VTK::ImagingCore VTK::ImagingGeneral
  Ceres::ceres PkgConfig::CJSON PkgConfig::LZ4 PkgConfig::LZMA ${AVM_OPENCV_DNN_LIBRARY} ${AVM_OPENCV_CORE_LIBRARY} m)
# The shipped library: the objects, exporting only the public API (AVM_API).
add_library(avm_logic SHARED)
target_link_libraries(avm_logic PRIVATE avm_logic_objects)
target_include_directories(avm_logic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(avm_logic PROPERTIES LINKER_LANGUAGE CXX VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
