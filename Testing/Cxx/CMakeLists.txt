# One C program per tested unit; each is a ctest test. AVM_TEST_DATA points at Testing/Data.
# avm_add_c_test(name [PRIVATE_API]): with PRIVATE_API the test links the library's objects
# (avm_logic_objects) instead of the shared library, so it can call private functions too.
function(avm_add_c_test name)
  cmake_parse_arguments(ARG "PRIVATE_API" "" "" ${ARGN})
  add_executable(${name} ${name}.c)
  target_compile_options(${name} PRIVATE ${AVM_WARNINGS})
  target_compile_definitions(${name} PRIVATE AVM_TEST_DATA="${AVM_SOURCE_DIR}/Testing/Data"
    AVM_RESOURCES_DIR="${AVM_RESOURCES_DIR}" AVM_BINARY="$<TARGET_FILE:avm>")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${AVM_LOGIC_PRIVATE_INCLUDE_DIRS})
  if(ARG_PRIVATE_API)
    target_link_libraries(${name} PRIVATE avm_logic_objects m)
    set_target_properties(${name} PROPERTIES LINKER_LANGUAGE CXX)
  else()
    target_link_libraries(${name} PRIVATE avm_logic m)
  endif()
  add_test(NAME ${name} COMMAND ${name})
endfunction()

avm_add_c_test(test_core)
# Atomic writes and bounded reads (private: core/avm_fileutil.c).
avm_add_c_test(test_fileutil PRIVATE_API)
# The thread helper's halves, with one thread and two (private: core/avm_parallel.c).
avm_add_c_test(test_parallel PRIVATE_API)
# The plugin entry point's table (generated from AVM_PLUGIN_FUNCTIONS) and its version check.
avm_add_c_test(test_plugin)
# The quad and hex quality kernels (core/avm_quad_metrics.c) against vtkMeshQuality.
avm_add_c_test(test_quad_metrics PRIVATE_API)
avm_add_c_test(test_template)
avm_add_c_test(test_markups)
# The surfaces area's small functions: rim cut planes over random rims, the structure map.
avm_add_c_test(test_surfaces)
# Reading segmentations: label maps and Slicer .seg.nrrd, every malformed file refused (private:
# surfaces/avm_segmentation.c, avm_seg_nrrd.c).
avm_add_c_test(test_segmentation PRIVATE_API)
target_link_libraries(test_segmentation PRIVATE ZLIB::ZLIB)
avm_add_c_test(test_evaluate)
# The closest-point BVH and the closest-point kernel (private: core/avm_bvh.c, avm_closest_point.c).
avm_add_c_test(test_bvh PRIVATE_API)
target_link_libraries(test_evaluate PRIVATE PkgConfig::CJSON)
avm_add_c_test(test_evaluate_cli)
target_link_libraries(test_evaluate_cli PRIVATE PkgConfig::CJSON)
add_dependencies(test_evaluate_cli avm)
avm_add_c_test(test_fe)
avm_add_c_test(test_measure)
# Fitted valves of both synthetic families against truth.json: 24 fits, about 75 s of CPU time
# (60-75 s user in runs at load 19, 2.3-2.9 min wall then); longer than the ~60 s rule because the
# issue asks for >= 24 fitted cases. The timeout allows a loaded machine running two tests at once.
avm_add_c_test(test_measure_cohort)
target_link_libraries(test_measure_cohort PRIVATE PkgConfig::CJSON)
# Cohort-sized property tests (many seeded fits) carry the label "cohort": the ASan + UBSan run
# leaves them out (10-20x slower there; their code paths are the unit tests' own).
set_tests_properties(test_measure_cohort PROPERTIES TIMEOUT 900 LABELS cohort)
# The IO bridges by format family (shared helpers in test_io_common.h).
avm_add_c_test(test_io_surface)
avm_add_c_test(test_io_quadmesh)
avm_add_c_test(test_io_volume)
# The library's own legacy .vtk and PLY parsers, good files and every kind of damage (private:
# io/avm_vtk_legacy.c, io/avm_ply.c).
avm_add_c_test(test_vtk_legacy PRIVATE_API)
avm_add_c_test(test_ply PRIVATE_API)
# The pre-check of VTK XML files (io/avm_io_xml_check.cxx) through the readers that run it.
avm_add_c_test(test_io_xml_check)
target_link_libraries(test_io_xml_check PRIVATE ZLIB::ZLIB)
# Writes and reads NIfTI files for Testing/Python/check_nifti_lps.py (nibabel cross-check).
add_executable(io_nifti_fixture io_nifti_fixture.c)
target_compile_options(io_nifti_fixture PRIVATE ${AVM_WARNINGS})
target_link_libraries(io_nifti_fixture PRIVATE avm_logic m)
# Inference with the shipped models on a generated case (no PyTorch; skipped without the models).
avm_add_c_test(test_infer)
# Test-time refinement onto generated CTs (avm_refine.h): perturbed meshes come back, right ones stay.
avm_add_c_test(test_refine)
set_tests_properties(test_infer PROPERTIES SKIP_RETURN_CODE 77)
# A CT against its model's training data, and the localiser chosen for a CT (private:
# infer/avm_infer_domain.c, avm_infer_choose.c; the choice with the shipped models).
avm_add_c_test(test_infer_domain PRIVATE_API)
target_link_libraries(test_infer_domain PRIVATE PkgConfig::CJSON)
# Patient-space resampling against exact answers (private: infer/avm_resample.c).
avm_add_c_test(test_resample PRIVATE_API)
# The safetensors reader: a good file, the shipped weights, every malformed header (private).
avm_add_c_test(test_safetensors PRIVATE_API)
# UNet-GCN's kernels on every SIMD path the machine runs, against a scalar reference (private).
avm_add_c_test(test_gcn_kernels PRIVATE_API)
avm_add_c_test(test_synth)
target_link_libraries(test_synth PRIVATE PkgConfig::CJSON)
avm_add_c_test(test_synth_pin)
target_link_libraries(test_synth_pin PRIVATE ZLIB::ZLIB)
avm_add_c_test(test_synth_family2)
target_link_libraries(test_synth_family2 PRIVATE PkgConfig::CJSON)
avm_add_c_test(test_synth_cli)
add_dependencies(test_synth_cli avm)
avm_add_c_test(test_fit PRIVATE_API)
avm_add_c_test(test_fit_cli)
# The fit and its quality report on 24 cases of two valve families (fit_stress_cases.h); 60-90 s.
avm_add_c_test(test_fit_stress PRIVATE_API)
set_tests_properties(test_fit_stress PROPERTIES TIMEOUT 600 LABELS cohort)
# The corner barrier of stages 3-5 on 24 stress cases of both families (about 100 s of CPU).
avm_add_c_test(test_fit_barrier PRIVATE_API)
set_tests_properties(test_fit_barrier PROPERTIES TIMEOUT 600 LABELS cohort)
add_dependencies(test_fit_cli avm)
# Stage 2 by placement through the targets' charts on 24 cases of two families; about 30 s.
avm_add_c_test(test_fit_place PRIVATE_API)
set_tests_properties(test_fit_place PROPERTIES TIMEOUT 300)
# The fit from polylines drawn the way the viewer's curve widget draws them (fit_handdrawn.h).
avm_add_c_test(test_fit_handdrawn PRIVATE_API)
add_dependencies(test_fit_handdrawn avm)
