# SPDX-License-Identifier: GPL-2.0-or-later
# TLED FEM: one kernel header (tled_kernels.h) run by a CPU backend (OpenMP) and, when nvcc is
# found, a CUDA backend.
find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(trephine_fem STATIC tled.cpp validation.cpp)
target_include_directories(trephine_fem PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(trephine_fem PUBLIC trephine_mesh PRIVATE OpenMP::OpenMP_CXX)
trephine_warnings(trephine_fem)
if(TREPHINE_HAVE_CUDA)
  target_sources(trephine_fem PRIVATE tled_cuda.cu)
  target_compile_definitions(trephine_fem PUBLIC TREPHINE_HAVE_CUDA)
  target_compile_options(trephine_fem PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:-diag-suppress=20012 --expt-relaxed-constexpr -lineinfo>)
  set_target_properties(trephine_fem PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  find_package(CUDAToolkit REQUIRED)
  target_link_libraries(trephine_fem PUBLIC CUDA::cudart)
endif()
