// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// One numerical kernel for CPU and GPU (as pbrt-v4 does): functions marked TREPHINE_HD compile
/// as `__host__ __device__` under nvcc and as plain inline functions otherwise, so the CPU
/// backend that CI tests runs the very code the CUDA backend runs.
/// Kernel headers use no exceptions, no virtuals, no heap and no iostream.
#if defined(__CUDACC__)
#define TREPHINE_HD __host__ __device__ inline
#define TREPHINE_DEVICE __device__ inline
#else
#define TREPHINE_HD inline
#define TREPHINE_DEVICE inline
#endif

#include <glm/glm.hpp>
