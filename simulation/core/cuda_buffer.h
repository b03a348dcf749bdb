// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// CUDA error checks and a typed device buffer, shared by the CUDA backends (FEM, ray caster).
/// Only for .cu translation units.
#include <cuda_runtime.h>

#include <string>
#include <vector>

#include "simulation/common/error.h"

namespace trephine::cuda {

inline void check(cudaError_t e, const char* what) {
    if (e != cudaSuccess) throw Error(std::string("CUDA: ") + what + ": " + cudaGetErrorString(e));
}
#define TREPHINE_CUDA(x) ::trephine::cuda::check((x), #x)

/// Estimate before allocating on the GPU: an Error naming the sizes when `bytes` exceeds what the
/// device has free (a CT or mesh too large for the card), instead of a failed cudaMalloc later.
inline void checkDeviceFits(std::size_t bytes, const char* what) {
    std::size_t freeB = 0, totalB = 0;
    if (cudaMemGetInfo(&freeB, &totalB) != cudaSuccess) return; // cudaMalloc will say what is wrong
    if (bytes > freeB)
        throw Error(std::string("GPU: ") + what + " needs " + std::to_string(bytes >> 20) + " MiB, but only " +
                    std::to_string(freeB >> 20) + " MiB of the card's " + std::to_string(totalB >> 20) +
                    " MiB are free (use the CPU path, or a smaller volume or mesh)");
}

/// `count` elements on the device; storage only grows (a smaller allocate keeps it).
template <class T> struct DeviceBuffer {
    T* ptr = nullptr;
    std::size_t count = 0, capacity = 0;
    DeviceBuffer() = default;
    DeviceBuffer(const DeviceBuffer&) = delete;
    DeviceBuffer& operator=(const DeviceBuffer&) = delete;
    ~DeviceBuffer() { cudaFree(ptr); }
    void allocate(std::size_t n) {
        if (n > capacity || !ptr) {
            cudaFree(ptr);
            ptr = nullptr;
            capacity = n;
            if (n) {
                checkDeviceFits(n * sizeof(T), "a buffer");
                TREPHINE_CUDA(cudaMalloc(&ptr, n * sizeof(T)));
            }
        }
        count = n;
    }
    void upload(const std::vector<T>& v) {
        allocate(v.size());
        if (!v.empty()) TREPHINE_CUDA(cudaMemcpy(ptr, v.data(), v.size() * sizeof(T), cudaMemcpyHostToDevice));
    }
    void download(std::vector<T>& v) const {
        v.resize(count);
        if (count) TREPHINE_CUDA(cudaMemcpy(v.data(), ptr, count * sizeof(T), cudaMemcpyDeviceToHost));
    }
    /// The same, ordered on `stream` only (not behind other work on the default stream, such as
    /// a renderer's frame); returns once the copy is done.
    void upload(const std::vector<T>& v, cudaStream_t stream) {
        allocate(v.size());
        if (!v.empty()) TREPHINE_CUDA(cudaMemcpyAsync(ptr, v.data(), v.size() * sizeof(T), cudaMemcpyHostToDevice, stream));
        TREPHINE_CUDA(cudaStreamSynchronize(stream));
    }
    void download(std::vector<T>& v, cudaStream_t stream) const {
        v.resize(count);
        if (count) TREPHINE_CUDA(cudaMemcpyAsync(v.data(), ptr, count * sizeof(T), cudaMemcpyDeviceToHost, stream));
        TREPHINE_CUDA(cudaStreamSynchronize(stream));
    }
    void zero() {
        if (count) TREPHINE_CUDA(cudaMemset(ptr, 0, count * sizeof(T)));
    }
};

} // namespace trephine::cuda
