# Unit and integration tests (ctest). Benchmarks live in Benchmarks/ and are not tests.
add_subdirectory(Cxx)
# FE export read back independently with meshio (python3-meshio): counts, connectivity, node sets.
add_test(NAME check_fe_export COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_fe_export.py $<TARGET_FILE:avm>)
# FEBio 4 (optional; not a Debian package): this cache variable, else febio4 on PATH (.ci/run adds
# a FEBio build lent to CI beside the checkout, when there is one). Tests that need it report
# themselves skipped.
set(AVM_FEBIO_EXECUTABLE "" CACHE FILEPATH "FEBio 4 solver (febio4); empty: looked up on PATH at test time")
# The FE export on fitted valves of both stress families (bench_fe_stress_fits fits cases 0-1 of
# each, noise-free and with 0.1 mm noise, with the default fit parameters; about 5 s of CPU per fit):
# shells keep the fitted nodes (.vtu, .inp, .feb) with normals on their shells' side; fold-free fits
# get solids meeting the contract's bars (judged with numpy), each initialised by FEBio. Skipped (77)
# while no fit is fold-free (the defaults' fits fold; with place_template=1 corner_barrier=1 they
# mostly do not: results/fe.md), or without FEBio.
add_test(NAME check_fe_solid_fits COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_fe_solid_fits.py $<TARGET_FILE:avm>
  $<TARGET_FILE:bench_fe_stress_fits> 2 "${AVM_FEBIO_EXECUTABLE}")
set_tests_properties(check_fe_solid_fits PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
# FEBio .feb against the FEBio 4 reader's rules and the .inp of the same mesh; FEBio solves them when found.
add_test(NAME check_feb_spec COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_feb_spec.py $<TARGET_FILE:avm>
  "${AVM_FEBIO_EXECUTABLE}")
# FEBio and CalculiX solve the same demo step and agree (about 40 s of CPU: label heavy); skipped without FEBio.
add_test(NAME check_fe_cross_solver COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_fe_cross_solver.py
  $<TARGET_FILE:avm> "${AVM_FEBIO_EXECUTABLE}")
# FEBio reads the leaflet fibre directions: a uniaxial patch of the exported fibre material is
# stiffer along the fibres than across, by the ratio its constants predict (about 10 s); skipped without FEBio.
add_test(NAME check_feb_fibres COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_feb_fibres.py
  $<TARGET_FILE:avm> "${AVM_FEBIO_EXECUTABLE}")
# The shell elements the writers choose bend as beam theory says on a flat strip, in FEBio and
# CalculiX (a few seconds); skipped without FEBio.
add_test(NAME check_fe_shell_plate COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_fe_shell_plate.py
  $<TARGET_FILE:avm> "${AVM_FEBIO_EXECUTABLE}")
set_tests_properties(check_fe_cross_solver check_feb_fibres check_fe_shell_plate PROPERTIES SKIP_RETURN_CODE 77)
# Python checks run with Debian's interpreter (python3-nibabel, python3-numpy).
add_test(NAME check_nifti_lps
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_nifti_lps.py $<TARGET_FILE:io_nifti_fixture>)
# Benchmarks: built, never run by ctest (Benchmarks/README.md: what each measures, how to run it, its results file).
add_executable(bench_fit Benchmarks/bench_fit.c)
target_include_directories(bench_fit PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/Cxx ${AVM_LOGIC_PRIVATE_INCLUDE_DIRS})
target_compile_options(bench_fit PRIVATE ${AVM_WARNINGS})
# bench_fit measures with the BVH (private): it links the library's objects (Logic/CMakeLists.txt).
target_link_libraries(bench_fit PRIVATE avm_logic_objects m)
set_target_properties(bench_fit PROPERTIES LINKER_LANGUAGE CXX)
# bench_fit_stress: the fit on both stress families against every bar (fit_stress_cases.h).
add_executable(bench_fit_stress Benchmarks/bench_fit_stress.c Benchmarks/fit_bench_common.c)
target_include_directories(bench_fit_stress PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/Cxx ${AVM_LOGIC_PRIVATE_INCLUDE_DIRS})
target_compile_options(bench_fit_stress PRIVATE ${AVM_WARNINGS})
target_link_libraries(bench_fit_stress PRIVATE avm_logic_objects m)
set_target_properties(bench_fit_stress PROPERTIES LINKER_LANGUAGE CXX)
# bench_fit_where: where on the template the fit's folded and out-of-angle quads are.
add_executable(bench_fit_where Benchmarks/bench_fit_where.c Benchmarks/fit_bench_common.c)
target_include_directories(bench_fit_where PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/Cxx ${AVM_LOGIC_PRIVATE_INCLUDE_DIRS})
target_compile_options(bench_fit_where PRIVATE ${AVM_WARNINGS})
target_link_libraries(bench_fit_where PRIVATE avm_logic_objects m)
set_target_properties(bench_fit_where PROPERTIES LINKER_LANGUAGE CXX)
# bench_fit_barrier: the corner barrier of stages 3-5, per stage, on the stress cases.
add_executable(bench_fit_barrier Benchmarks/bench_fit_barrier.c Benchmarks/fit_bench_common.c)
target_include_directories(bench_fit_barrier PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/Cxx ${AVM_LOGIC_PRIVATE_INCLUDE_DIRS})
target_compile_options(bench_fit_barrier PRIVATE ${AVM_WARNINGS})
target_link_libraries(bench_fit_barrier PRIVATE avm_logic_objects m)
set_target_properties(bench_fit_barrier PROPERTIES LINKER_LANGUAGE CXX)
# bench_fe_stress_fits: the same cohort's fitted meshes written out for bench_fe_solid.py --stress.
add_executable(bench_fe_stress_fits Benchmarks/bench_fe_stress_fits.c Benchmarks/fit_bench_common.c)
target_include_directories(bench_fe_stress_fits PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/Cxx ${AVM_LOGIC_PRIVATE_INCLUDE_DIRS})
target_compile_options(bench_fe_stress_fits PRIVATE ${AVM_WARNINGS})
target_link_libraries(bench_fe_stress_fits PRIVATE avm_logic_objects m)
set_target_properties(bench_fe_stress_fits PROPERTIES LINKER_LANGUAGE CXX)
# bench_fe_export: the FE export step by step (read, the offset's steps, checks, each writer, shells).
add_executable(bench_fe_export Benchmarks/bench_fe_export.c)
target_compile_options(bench_fe_export PRIVATE ${AVM_WARNINGS})
target_link_libraries(bench_fe_export PRIVATE avm_logic m)
add_executable(bench_synth Benchmarks/bench_synth.c)
target_compile_options(bench_synth PRIVATE ${AVM_WARNINGS})
target_link_libraries(bench_synth PRIVATE avm_logic PkgConfig::CJSON m)
if(AVM_BUILD_VIEWER)
  add_subdirectory(Gui)
endif()
# Bad-input corpus (Testing/Data/bad): every avm command that reads each kind must refuse each
# file with one message naming it, without a crash and without leaving an output behind.
add_test(NAME check_bad_corpus
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_bad_corpus.py $<TARGET_FILE:avm>
          ${CMAKE_CURRENT_SOURCE_DIR}/Data ${AVM_RESOURCES_DIR})
# SIGKILL during `avm fit` and `avm export`: the output is the old file or the complete new one.
add_test(NAME check_sigkill COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_sigkill.py $<TARGET_FILE:avm> 4)
# avm infer (C + OpenCV dnn) vs PyTorch on the same input (1e-3 mm), mismatched/non-model refusals (python3-torch, python3-onnx).
add_test(NAME check_infer_vs_torch COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_infer_vs_torch.py $<TARGET_FILE:avm>)
# The same CT stored 6 ways (RAS, LAS, LPI, two axis permutations) and as a DICOM series (python3-pydicom):
# avm infer's nodes within 0.05 mm of the LPS-stored CT's; oblique storage: exact on a linear CT, bounded on a real one.
add_test(NAME check_infer_orientations COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_infer_orientations.py
         $<TARGET_FILE:avm> ${AVM_RESOURCES_DIR}/Models/avm_unetdisp.onnx)
# The same with the model trained on both families, whose any-field-of-view localisers move the crop on the oblique
# copy: its sidecar's re-centring (recentre_passes) must hold the oblique bound too.
add_test(NAME check_infer_orientations_mixed COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_infer_orientations.py
         $<TARGET_FILE:avm> ${AVM_RESOURCES_DIR}/Models/avm_unetdisp_mixed.onnx)
# avm infer without --model on a 180 mm CT: the any-field-of-view localiser is chosen (by the default model's
# sidecar training_data), says so, and the centre is within 2 mm (about 10 s of CPU, 45 s wall at load 8).
add_test(NAME check_infer_fov COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_infer_fov.py $<TARGET_FILE:avm>)
# avm infer --refine-iterations outside 1..20 or not an integer: exit 2 naming the option, nothing read or written.
add_test(NAME check_infer_options COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_infer_options.py $<TARGET_FILE:avm>)
# avm infer with UNet-GCN (OpenCV dnn CNN + C graph convolutions, safetensors weights) vs PyTorch (1e-3 mm),
# and models whose sidecar, CNN outputs or weights do not match refused (python3-torch, python3-onnx).
add_test(NAME check_unetgcn_vs_torch COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_unetgcn_vs_torch.py $<TARGET_FILE:avm>)
# The training loss is paper eq. 1 (explicit loops) and the ONNX-safe upsampling equals trilinear (python3-torch).
add_test(NAME check_loss_eq1 COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_loss_eq1.py)
# 3D Slicer CLI modules: --xml well-formed and structurally valid SlicerExecutionModel, every declared
# parameter accepted in a Slicer-style run (wrappers in bin/slicer-modules), declared outputs written.
add_test(NAME check_slicer_modules
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_slicer_modules.py $<TARGET_FILE:avm> ${AVM_SOURCE_DIR})

# Slicer's own description parser (SlicerExecutionModel's ModuleDescriptionParser, as `semcheck`)
# on every module's --xml: found on PATH or given as AVM_SEMCHECK_EXECUTABLE; skipped without it.
find_program(AVM_SEMCHECK_EXECUTABLE semcheck DOC "SlicerExecutionModel description checker (semcheck)")
if(NOT AVM_SEMCHECK_EXECUTABLE)
  set(AVM_SEMCHECK_EXECUTABLE "")
endif()
add_test(NAME check_slicer_parser
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_slicer_parser.py $<TARGET_FILE:avm> "${AVM_SEMCHECK_EXECUTABLE}")
set_tests_properties(check_slicer_parser PROPERTIES SKIP_RETURN_CODE 77)
# avm batch, local executor: failures isolated and listed, report = evaluate JSON, resume, stale-input rerun.
add_test(NAME check_batch_local COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_batch_local.py $<TARGET_FILE:avm>)
# avm batch --executor slurm on a single-node Slurm (slurm-wlm + munge) started by the test; skipped
# (exit 77) only when the cluster cannot start (not installed, not root, daemons fail).
add_test(NAME check_batch_slurm
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_batch_slurm.py $<TARGET_FILE:avm> ${AVM_RESOURCES_DIR})
set_tests_properties(check_batch_slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180 RUN_SERIAL TRUE)
# avm demo end to end (the README's demo command without the setup): every step, then the FE files
# read back by meshio / ElementTree with the summary's counts, and the measurements (python3-meshio).
# avm surfaces on two generated label maps and a Slicer .seg.nrrd written by the test, distances to
# the generating surfaces, refusals, avm fit on the result and on the generating surfaces: about 30 s
# of CPU (50 s wall at load 3, 130 s at load 19).
add_test(NAME check_surfaces COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_surfaces.py $<TARGET_FILE:avm>)
set_tests_properties(check_surfaces PROPERTIES TIMEOUT 400)
# Training on a manifest end to end (4 generated cases; UNet-Disp 1 epoch, base width 4; UNet-GCN quad
# 2 steps from the same manifest; refusals of bad manifests; avm infer --model on both results, the
# training-data warnings): about 33 s of CPU, mostly PyTorch start-up and the fits; the training runs at nice 19, so a loaded machine stretches the wall
# time (23 min at load 20 with every other engineer's jobs).
add_test(NAME check_train_manifest COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_train_manifest.py $<TARGET_FILE:avm>)
set_tests_properties(check_train_manifest PROPERTIES TIMEOUT 900)
# Drivers of many avm processes, fits or solver runs carry the label "heavy": the ASan + UBSan run
# of .ci/quickstart.sh leaves them out (their C code paths are the unit tests' own, and under the
# sanitizers they would take most of CI's time).
set_tests_properties(check_fe_solid_fits check_surfaces check_train_manifest check_fe_cross_solver
  PROPERTIES LABELS heavy)
# avm demo end to end (the README's demo command without the setup): every step, then the FE files
# read back by meshio / ElementTree with the summary's counts, and the measurements (python3-meshio).
add_test(NAME check_demo COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/Python/check_demo.py $<TARGET_FILE:avm>)
set_tests_properties(check_demo PROPERTIES TIMEOUT 600)
