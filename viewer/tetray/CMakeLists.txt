# SPDX-License-Identifier: GPL-2.0-or-later
# The tetrahedral ray caster: one kernel header run by a CPU backend (OpenMP) and, when nvcc is
# found, a CUDA backend. Pure core (std + GLM + CUDA): builds with TREPHINE_CORE_ONLY.
find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(trephine_tetray STATIC tetray.cpp study.cpp)
target_include_directories(trephine_tetray PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_tetray PUBLIC trephine_mesh PRIVATE OpenMP::OpenMP_CXX)
trephine_warnings(trephine_tetray)
if(TREPHINE_HAVE_CUDA)
  target_sources(trephine_tetray PRIVATE tetray_cuda.cu)
  target_compile_definitions(trephine_tetray PUBLIC TREPHINE_HAVE_CUDA)
  target_compile_options(trephine_tetray PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:-diag-suppress=20012 --expt-relaxed-constexpr -lineinfo>)
  find_package(CUDAToolkit REQUIRED)
  target_link_libraries(trephine_tetray PUBLIC CUDA::cudart)
endif()
