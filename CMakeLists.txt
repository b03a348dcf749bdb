# SPDX-License-Identifier: GPL-2.0-or-later
cmake_minimum_required(VERSION 3.22)

# nvcc lives outside PATH on the machines we build on; point CMake at it before the project
# call so that check_language(CUDA) can find it.
if(NOT DEFINED CMAKE_CUDA_COMPILER AND NOT DEFINED ENV{CUDACXX} AND EXISTS /usr/local/cuda/bin/nvcc)
  set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc CACHE FILEPATH "CUDA compiler")
endif()

# A compiler cache where one is installed (scripts/setup installs ccache): a rebuild of unchanged
# sources, e.g. a fresh clone or a switched branch, costs seconds instead of the full 2-core build.
# Set before project() so that every language's launcher is known when it is enabled.
option(TREPHINE_CCACHE "Compile through ccache when it is found" ON)
if(TREPHINE_CCACHE)
  find_program(TREPHINE_CCACHE_PROGRAM ccache)
  if(TREPHINE_CCACHE_PROGRAM)
    # base_dir: paths under the source tree are hashed relative to it, so that another clone
    # of the project (CI's fresh clone in another folder) hits the same cache entries.
    foreach(lang C CXX CUDA)
      if(NOT DEFINED CMAKE_${lang}_COMPILER_LAUNCHER)
        set(CMAKE_${lang}_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
            ${TREPHINE_CCACHE_PROGRAM} CACHE STRING "")
      endif()
    endforeach()
  endif()
endif()

# C is enabled because ITK's CMake configuration probes HDF5 with the C compiler.
project(Trephine VERSION 0.1.0 DESCRIPTION "Neurosurgery planning and simulation" LANGUAGES C CXX)

option(TREPHINE_CORE_ONLY "Build only the std+GLM(+CUDA) cores, their tests and benchmarks" OFF)
option(TREPHINE_ENABLE_CUDA "Build the CUDA backends when nvcc is found" ON)
option(TREPHINE_BUILD_TESTS "Build the test suite" ON)
option(TREPHINE_BUILD_BENCH "Build the benchmarks" ON)
option(TREPHINE_SANITIZE "AddressSanitizer + UndefinedBehaviorSanitizer on everything built (scripts/test --sanitize)" OFF)
option(TREPHINE_FUZZ "libFuzzer targets for every parser (clang; scripts/fuzz); in a core build adds the parser libraries" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(TrephineHelpers)

# ---- Sanitizers and fuzzing (C and C++ only; nvcc never sees these flags) -----------------------
if(TREPHINE_SANITIZE)
  add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:-fsanitize=address,undefined>
                      $<$<COMPILE_LANGUAGE:C,CXX>:-fno-sanitize-recover=undefined>
                      $<$<COMPILE_LANGUAGE:C,CXX>:-fno-omit-frame-pointer>)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TREPHINE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "TREPHINE_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options($<$<COMPILE_LANGUAGE:C,CXX>:-fsanitize=fuzzer-no-link>)
endif()

# ---- GLM: the one dependency every core has -------------------------------------------------
find_path(GLM_INCLUDE_DIR glm/glm.hpp DOC "folder holding glm/glm.hpp")
if(NOT GLM_INCLUDE_DIR)
  message(FATAL_ERROR "GLM not found: install libglm-dev (scripts/setup) or pass -DGLM_INCLUDE_DIR=")
endif()
add_library(trephine_glm INTERFACE)
target_include_directories(trephine_glm SYSTEM INTERFACE ${GLM_INCLUDE_DIR})
# No GLM_FORCE_CUDA: with nvcc 13 it makes GLM stop (see shared/GPU.md).
target_compile_definitions(trephine_glm INTERFACE GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)

# ---- CUDA (optional) --------------------------------------------------------------------------
set(TREPHINE_HAVE_CUDA OFF)
if(TREPHINE_ENABLE_CUDA)
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90 CACHE STRING "CUDA architectures (default: Hopper, sm_90)")
    endif()
    enable_language(CUDA)
    set(CMAKE_CUDA_STANDARD 17) # CMake 3.25 does not know nvcc 13's C++20 flag; kernels are C++17
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    set(TREPHINE_HAVE_CUDA ON)
    message(STATUS "Trephine: CUDA backends on (${CMAKE_CUDA_COMPILER}, arch ${CMAKE_CUDA_ARCHITECTURES})")
  else()
    message(STATUS "Trephine: nvcc not found, CPU paths only")
  endif()
endif()

find_package(Threads REQUIRED)

if(TREPHINE_BUILD_TESTS)
  enable_testing()
  # A bare GPU machine has no GoogleTest package: build it from a carried source tree
  # (-DTREPHINE_GTEST_SOURCE_DIR=.gpu/googletest, a copy of Debian's /usr/src/googletest).
  set(TREPHINE_GTEST_SOURCE_DIR "" CACHE PATH "GoogleTest sources, used when no GTest package is found")
  find_package(GTest QUIET)
  if(NOT GTest_FOUND)
    if(NOT TREPHINE_GTEST_SOURCE_DIR)
      message(FATAL_ERROR "GoogleTest not found: install libgtest-dev (scripts/setup) or pass -DTREPHINE_GTEST_SOURCE_DIR=")
    endif()
    set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
    add_subdirectory(${TREPHINE_GTEST_SOURCE_DIR} ${CMAKE_BINARY_DIR}/_gtest EXCLUDE_FROM_ALL)
    add_library(GTest::gtest_main ALIAS gtest_main)
    add_library(GTest::gtest ALIAS gtest)
  endif()
endif()

# ---- The layers, dependencies pointing one way: simulation <- viewer <- planning/stylefx <- app --
add_subdirectory(simulation)
add_subdirectory(app/session) # the session layer: cores only, so also in core builds
if(TREPHINE_CORE_ONLY)
  add_subdirectory(viewer) # only its pure cores
  if(NOT TREPHINE_FUZZ)
    add_subdirectory(planning/risk) # the risk map (std + GLM + CUDA); planning/ adds it otherwise
  endif()
endif()
set(TREPHINE_ITK_COMPONENTS
  ITKCommon ITKIOImageBase ITKIONRRD ITKIOMeta ITKIONIFTI ITKIOGDCM ITKGDCM
  ITKRegistrationMethodsv4 ITKOptimizersv4 ITKMetricsv4 ITKSmoothing ITKTransform
  ITKIOTransformBase ITKIOTransformInsightLegacy ITKIOTransformHDF5 ITKSpatialObjects)
if(TREPHINE_CORE_ONLY AND TREPHINE_FUZZ)
  # The parsers' libraries on top of the cores: case files (ITK, libarchive), plans, styles.
  find_package(ITK 5.2 REQUIRED COMPONENTS ${TREPHINE_ITK_COMPONENTS})
  find_package(LibArchive REQUIRED)
  find_package(pugixml REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel IOXML)
  add_subdirectory(planning)
  add_subdirectory(stylefx)
  add_subdirectory(app/training) # metrics.json, the history's files
endif()
if(NOT TREPHINE_CORE_ONLY)
  find_package(Qt6 6.2 REQUIRED COMPONENTS Core Gui Widgets OpenGLWidgets Svg Test)
  find_package(VTK 9.1 REQUIRED COMPONENTS
    CommonCore CommonDataModel CommonExecutionModel CommonMath CommonTransforms
    ImagingCore IOImage InteractionStyle
    RenderingCore RenderingOpenGL2 RenderingVolume RenderingVolumeOpenGL2
    RenderingFreeType RenderingAnnotation
    FiltersCore FiltersGeneral ImagingGeneral IOXML)
  find_package(ITK 5.2 REQUIRED COMPONENTS ${TREPHINE_ITK_COMPONENTS})
  find_package(PkgConfig REQUIRED)
  find_package(LibArchive REQUIRED)
  find_package(pugixml REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  add_subdirectory(resources)
  add_subdirectory(viewer)
  add_subdirectory(planning)
  add_subdirectory(stylefx)
endif()
if(TREPHINE_BUILD_BENCH OR NOT TREPHINE_CORE_ONLY)
  add_subdirectory(bench)
endif()
if(NOT TREPHINE_CORE_ONLY)
  add_subdirectory(app)
endif()
if(TREPHINE_FUZZ)
  add_subdirectory(fuzz)
endif()

if(TREPHINE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
