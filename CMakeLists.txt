cmake_minimum_required(VERSION 3.20)
# VTK's config needs language C enabled (VTK::mpi links MPI::MPI_C).
project(AorticValveMesher VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AVM_WERROR "Treat warnings as errors" ON)
option(AVM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(AVM_BUILD_VIEWER "Build the Qt/VTK viewer, its widgets and the GUI tests" ON)
# libFuzzer harnesses of Testing/Fuzz (clang only): a separate build tree that holds the logic
# library (instrumented with ASan + UBSan + coverage) and the harnesses, nothing else.
option(AVM_FUZZ "Build the libFuzzer harnesses (clang only; builds only Logic and Testing/Fuzz)" OFF)

set(AVM_WARNINGS -Wall -Wextra -Wshadow -Wno-unused-parameter)
if(AVM_WERROR)
  list(APPEND AVM_WARNINGS -Werror)
endif()
if(AVM_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang" OR NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AVM_FUZZ=ON needs clang: cmake -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(AVM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(VTK REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonExecutionModel CommonTransforms
  IOCore IOGeometry IOPLY IOLegacy IOXML IOImage
  FiltersCore FiltersGeneral FiltersGeometry FiltersVerdict FiltersModeling
  ImagingCore ImagingGeneral
  OPTIONAL_COMPONENTS GUISupportQt RenderingOpenGL2 RenderingAnnotation RenderingFreeType InteractionStyle InteractionWidgets FiltersSources CommonColor)  # viewer (Widgets/)
find_package(Ceres REQUIRED)
find_package(ZLIB REQUIRED)  # gzip checks ahead of VTK's NRRD reader
find_package(PkgConfig REQUIRED)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
# LZ4 and LZMA (the compressors VTK XML files may name): the last cell offset of a compressed
# .vtp/.vtu is decompressed ahead of VTK (Logic/src/io/avm_io_xml_check.h).
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(LZMA REQUIRED IMPORTED_TARGET liblzma)

set(AVM_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(AVM_RESOURCES_DIR ${CMAKE_CURRENT_SOURCE_DIR}/Resources)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

enable_testing()
add_subdirectory(Logic)
if(AVM_FUZZ)
  add_subdirectory(Testing/Fuzz)
  return()
endif()
if(AVM_BUILD_VIEWER)
  add_subdirectory(Widgets)
endif()
add_subdirectory(AorticValveMesher)
add_subdirectory(Testing)
