// SPDX-License-Identifier: GPL-2.0-or-later
// The CUDA backend of the TLED solver: the same tled_kernels.h functions the CPU backend runs,
// one thread per element and one per node, with the four race-free assembly methods. Sub-steps
// are batched into CUDA graphs so that small meshes are not dominated by launch overhead.
#include <cooperative_groups.h>
#include <cuda_runtime.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "simulation/core/cuda_buffer.h"
#include "simulation/fem/tled.h"

namespace trephine::fem {
namespace {

using cuda::DeviceBuffer;

struct DeviceView {
    const glm::ivec4* __restrict__ tets;
    /// Per element, 48 bytes in three 16-byte loads: Dm⁻¹ (9 floats, glm's column order), V0, λ, μ.
    const float4* __restrict__ element;
    const float* __restrict__ mass;
    const unsigned* __restrict__ flags;
    const glm::dvec3* __restrict__ targets;
    const glm::vec3* __restrict__ ext;
    glm::dvec3* u;
    glm::dvec3* aux;
    AssemblyView assembly; ///< the scatter/gather's storage (tled_kernels.h)
    int E, N;
};

/// One element's constants: its corners (one 16-byte load) and Dm⁻¹, V0 and its Lamé parameters
/// (three), where separate arrays took 4 + 12 loads of 4 bytes.
struct ElementData {
    glm::ivec4 t;
    glm::mat3 DmInv;
    float V0;
    Lame lame;
};
__device__ inline glm::ivec4 loadTet(const DeviceView& d, int e) {
    const int4 q = __ldg(reinterpret_cast<const int4*>(d.tets) + e);
    return {q.x, q.y, q.z, q.w};
}
__device__ inline ElementData loadElement(const DeviceView& d, int e) {
    ElementData r;
    r.t = loadTet(d, e);
    const float4 a = __ldg(d.element + 3 * e), b = __ldg(d.element + 3 * e + 1), c = __ldg(d.element + 3 * e + 2);
    r.DmInv = glm::mat3(a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w, c.x);
    r.V0 = c.y;
    r.lame = Lame{c.z, c.w};
    return r;
}
/// The host side of loadElement's layout.
std::vector<float4> packElements(const TledModel& m) {
    std::vector<float4> out(3 * m.tets.size());
    for (std::size_t e = 0; e < m.tets.size(); ++e) {
        const glm::mat3& D = m.DmInv[e];
        out[3 * e] = make_float4(D[0][0], D[0][1], D[0][2], D[1][0]);
        out[3 * e + 1] = make_float4(D[1][1], D[1][2], D[2][0], D[2][1]);
        out[3 * e + 2] = make_float4(D[2][2], m.volume[e], m.lame[e].lambda, m.lame[e].mu);
    }
    return out;
}

// Programmatic dependent launch (sm_90): a step kernel launched with the attribute starts while
// the kernel before it finishes, loads what no kernel of a batch writes (the mesh, the masses,
// the loads), then waits for it; the next kernel may start once this one is past its wait (so
// what it loads early was written before the kernel this one waited for). Without the attribute
// both are no-ops and the kernels run one after the other as before.
__device__ inline void waitForPrecedingKernel() {
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ >= 900
    asm volatile("griddepcontrol.wait;" ::: "memory");
#endif
}
__device__ inline void letNextKernelStart() {
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ >= 900
    asm volatile("griddepcontrol.launch_dependents;" ::: "memory");
#endif
}

/// Element e's step constants that no batch writes: its slots (Ell, SlicedEll).
template <int A> __device__ inline int4 elementSlots(const DeviceView& d, int e) {
    if constexpr (A == int(Assembly::Ell) || A == int(Assembly::SlicedEll))
        return __ldg(reinterpret_cast<const int4*>(cornerSlots<A>(d.assembly, e)));
    else
        return int4{};
}

/// The element phase of a step for element e, from its loaded constants.
template <int A> __device__ inline void elementPhase(const DeviceView& d, const StressSettings& st, int e, const ElementData& m, const int4& s) {
    const glm::ivec4 t = m.t;
    const ElementForces f = elementForces(d.u[t.x], d.u[t.y], d.u[t.z], d.u[t.w], m.DmInv, m.V0, m.lame, st);
    if constexpr (A == int(Assembly::Ell) || A == int(Assembly::SlicedEll)) {
        const int slot[4] = {s.x, s.y, s.z, s.w};
        storeCornerForces(d.assembly.matrix, slot, f);
    } else {
        scatterElementForces<A>(d.assembly, e, t, f);
    }
}

/// The node phase of a step for node n, from its mass and load.
template <int A>
__device__ inline void nodePhase(const DeviceView& d, const StepCoefficients& c, Integrator integ, int n, float mass, const glm::vec3& ext) {
    glm::dvec3 x = d.u[n], aux = d.aux[n]; // issued before the gather's loads
    const glm::vec3 f = gatherNodeForce<A>(d.assembly, n);
    nodeUpdate(x, aux, f + ext, mass, d.flags[n], d.targets[n], c, integ);
    d.u[n] = x;
    d.aux[n] = aux;
}

/// Tiled: the element phase of tile `tile` by the whole block (kTileElements threads, every one
/// calls it): the corners into shared memory, then the tile's partials, written contiguously.
/// `live`: this thread's element exists (the last tile may be short).
__device__ inline void tiledElementPhase(const DeviceView& d, const StressSettings& st, int tile, bool live, const ElementData& m,
                                         glm::vec3* corners) {
    if (live) {
        const glm::ivec4 t = m.t;
        const ElementForces f = elementForces(d.u[t.x], d.u[t.y], d.u[t.z], d.u[t.w], m.DmInv, m.V0, m.lame, st);
        for (int k = 0; k < 4; ++k) corners[threadIdx.x * 4 + k] = f.f[k];
    }
    __syncthreads();
    const int p1 = d.assembly.tileOffset[tile + 1];
    for (int p = d.assembly.tileOffset[tile] + int(threadIdx.x); p < p1; p += kTileElements)
        d.assembly.partial[p] = tilePartialSum(d.assembly, corners, p);
    __syncthreads(); // the corners are read before the next tile or step overwrites them
}

template <int A> __global__ void elementKernel(DeviceView d, StressSettings st) {
    if constexpr (A == int(Assembly::Tiled)) { // launched with kTileElements threads a block: one tile each
        __shared__ glm::vec3 corners[4 * kTileElements];
        const int e = blockIdx.x * kTileElements + threadIdx.x;
        const bool live = e < d.E;
        ElementData m{};
        if (live) m = loadElement(d, e);
        waitForPrecedingKernel();
        letNextKernelStart();
        tiledElementPhase(d, st, int(blockIdx.x), live, m, corners);
        return;
    }
    const int e = blockIdx.x * blockDim.x + threadIdx.x;
    const bool live = e < d.E;
    ElementData m{};
    int4 s{};
    if (live) { // the mesh and its slots: never written by a batch
        m = loadElement(d, e);
        s = elementSlots<A>(d, e);
    }
    waitForPrecedingKernel();
    letNextKernelStart();
    if (live) elementPhase<A>(d, st, e, m, s);
}

template <int A> __global__ void nodeKernel(DeviceView d, StepCoefficients c, Integrator integ) {
    const int n = blockIdx.x * blockDim.x + threadIdx.x;
    const bool live = n < d.N;
    float mass = 0.0f;
    glm::vec3 ext(0.0f);
    if (live) { // masses and loads change between batches only
        mass = d.mass[n];
        ext = d.ext[n];
    }
    waitForPrecedingKernel();
    letNextKernelStart();
    if (live) nodePhase<A>(d, c, integ, n, mass, ext);
}

/// A batch's `steps` steps in one cooperative launch (FemOptions::persistentSteps): the grid stays
/// resident and a grid-wide barrier stands where each kernel boundary stood, so a step costs two
/// barriers instead of two launches. The same phases in the same order as elementKernel and
/// nodeKernel: the same bits. Where every thread has at most one element and one node, their
/// constants (the tet, Dm⁻¹, V0, Lamé, the slots, the mass, the load) stay in registers for the
/// whole batch instead of being loaded again each step.
template <int A> __global__ void __launch_bounds__(128) persistentStepsKernel(DeviceView d, StressSettings st, StepCoefficients c,
                                                                            Integrator integ, int steps) {
    static_assert(kTileElements == 128, "a persistent block runs one tile at a time");
    cooperative_groups::grid_group grid = cooperative_groups::this_grid();
    const int first = blockIdx.x * blockDim.x + threadIdx.x, stride = gridDim.x * blockDim.x;
    if constexpr (A == int(Assembly::Tiled)) {
        __shared__ glm::vec3 corners[4 * kTileElements];
        const int tiles = (d.E + kTileElements - 1) / kTileElements;
        const bool resident = tiles <= int(gridDim.x) && d.N <= stride;
        ElementData m{};
        float mass = 0.0f;
        glm::vec3 ext(0.0f);
        if (resident && first < d.E) m = loadElement(d, first);
        if (resident && first < d.N) {
            mass = d.mass[first];
            ext = d.ext[first];
        }
        for (int k = 0; k < steps; ++k) {
            if (resident) {
                if (int(blockIdx.x) < tiles) tiledElementPhase(d, st, int(blockIdx.x), first < d.E, m, corners);
            } else {
                for (int t = int(blockIdx.x); t < tiles; t += int(gridDim.x)) {
                    const int e = t * kTileElements + int(threadIdx.x);
                    tiledElementPhase(d, st, t, e < d.E, e < d.E ? loadElement(d, e) : ElementData{}, corners);
                }
            }
            grid.sync();
            if (resident) {
                if (first < d.N) nodePhase<A>(d, c, integ, first, mass, ext);
            } else {
                for (int n = first; n < d.N; n += stride) nodePhase<A>(d, c, integ, n, d.mass[n], d.ext[n]);
            }
            if (k + 1 < steps) grid.sync();
        }
        return;
    }
    if (d.E <= stride && d.N <= stride) {
        const bool le = first < d.E, ln = first < d.N;
        ElementData m{};
        int4 s{};
        float mass = 0.0f;
        glm::vec3 ext(0.0f);
        if (le) {
            m = loadElement(d, first);
            s = elementSlots<A>(d, first);
        }
        if (ln) {
            mass = d.mass[first];
            ext = d.ext[first];
        }
        for (int k = 0; k < steps; ++k) {
            if (le) elementPhase<A>(d, st, first, m, s);
            grid.sync();
            if (ln) nodePhase<A>(d, c, integ, first, mass, ext);
            if (k + 1 < steps) grid.sync();
        }
        return;
    }
    for (int k = 0; k < steps; ++k) {
        for (int e = first; e < d.E; e += stride) elementPhase<A>(d, st, e, loadElement(d, e), elementSlots<A>(d, e));
        grid.sync();
        for (int n = first; n < d.N; n += stride) nodePhase<A>(d, c, integ, n, d.mass[n], d.ext[n]);
        if (k + 1 < steps) grid.sync();
    }
}

// ---- Guards, contact read-back and sparse boundary: reductions on the device ------------------

/// The sums of one guard pass (and of a contact read-back), reduced on the device.
struct DeviceSums {
    double kinetic, strain;
    int inverted, nonFinite;
    unsigned criticalBits, scaledBits; ///< non-negative floats order as their bits
    double addedKg;
    int scaled;
    double force[3];
    unsigned long long maxU2Bits; ///< non-negative doubles order as their bits
    int held;                     ///< a contact batch's held nodes
};

__global__ void initSums(DeviceSums* s) {
    *s = DeviceSums{};
    s->criticalBits = s->scaledBits = __float_as_uint(3.0e38f);
}

__device__ inline double warpSum(double v) {
    for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
    return v;
}
__device__ inline int warpSum(int v) {
    for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
    return v;
}
__device__ inline float warpMin(float v) {
    for (int o = 16; o > 0; o >>= 1) v = fminf(v, __shfl_down_sync(0xffffffffu, v, o));
    return v;
}
__device__ inline bool warpLeader() { return (threadIdx.x & 31) == 0; }

__device__ inline glm::dvec3 guardDisp(const DeviceView& d, const glm::dvec3* u, int n, bool probe) {
    return probe ? probedDisplacement(u[n], d.flags[n], d.targets[n]) : u[n];
}

// Blocks are whole warps and every lane takes part in the shuffles (out-of-range lanes add 0).
__global__ void guardNodeKernel(DeviceView d, const glm::dvec3* u, const glm::dvec3* aux, bool probe, double dt, Integrator integ,
                                DeviceSums* out) {
    const int n = blockIdx.x * blockDim.x + threadIdx.x;
    double k = 0, u2 = 0;
    int bad = 0;
    if (n < d.N) {
        const glm::dvec3 un = guardDisp(d, u, n, probe);
        bad = finiteDisplacement(un) ? 0 : 1;
        if (!bad) u2 = glm::dot(un, un);
        k = nodeKinetic(un, aux[n], d.mass[n], dt, integ);
    }
    k = warpSum(k);
    bad = warpSum(bad);
    for (int o = 16; o > 0; o >>= 1) u2 = fmax(u2, __shfl_down_sync(0xffffffffu, u2, o));
    if (warpLeader()) {
        if (k != 0) atomicAdd(&out->kinetic, k);
        if (bad) atomicAdd(&out->nonFinite, bad);
        if (u2 > 0) atomicMax(&out->maxU2Bits, static_cast<unsigned long long>(__double_as_longlong(u2)));
    }
}

__global__ void guardElementKernel(DeviceView d, const glm::dvec3* u, bool probe, StressSettings st, const float* restStep,
                                   const float* stepScale, float* keptSteps, DeviceSums* out) {
    const int e = blockIdx.x * blockDim.x + threadIdx.x;
    double strain = 0;
    int inv = 0;
    float step = 3.0e38f, scaled = 3.0e38f;
    if (e < d.E) {
        const ElementData m = loadElement(d, e);
        const glm::ivec4 t = m.t;
        const bool all = d.flags[t.x] == kNodeConstrained && d.flags[t.y] == kNodeConstrained && d.flags[t.z] == kNodeConstrained &&
                         d.flags[t.w] == kNodeConstrained;
        const ElementGuard g = elementGuard(guardDisp(d, u, t.x, probe), guardDisp(d, u, t.y, probe), guardDisp(d, u, t.z, probe),
                                            guardDisp(d, u, t.w, probe), m.DmInv, m.V0, m.lame, st, restStep[e], all);
        strain = g.strain;
        inv = g.inverted;
        step = g.step;
        scaled = g.step * stepScale[e];
        if (keptSteps) keptSteps[e] = g.step;
    }
    strain = warpSum(strain);
    inv = warpSum(inv);
    step = warpMin(step);
    scaled = warpMin(scaled);
    if (warpLeader()) {
        if (strain != 0) atomicAdd(&out->strain, strain);
        if (inv) atomicAdd(&out->inverted, inv);
        if (step < 3.0e38f) atomicMin(&out->criticalBits, __float_as_uint(step));
        if (scaled < 3.0e38f) atomicMin(&out->scaledBits, __float_as_uint(scaled));
    }
}

__global__ void rescaleKernel(int E, const float* steps, float target, const float* elementMass, float* stepScale, float* cornerMass,
                              DeviceSums* out) {
    const int e = blockIdx.x * blockDim.x + threadIdx.x;
    double extra = 0;
    int scaled = 0;
    if (e < E) {
        float sc = 1.0f;
        extra = dynamicExtraMass(steps[e], target, elementMass[e], sc);
        stepScale[e] = sc;
        scaled = steps[e] < target ? 1 : 0;
        cornerMass[e] = scaled ? float(extra / 4.0) : 0.0f;
    }
    extra = warpSum(extra);
    scaled = warpSum(scaled);
    if (warpLeader() && scaled) {
        atomicAdd(&out->addedKg, extra);
        atomicAdd(&out->scaled, scaled);
    }
}

/// The node masses under dynamic scaling, gathered in element order (no float atomics).
__global__ void scaledMassKernel(int N, const float* baseMass, const int* incOffset, const int* incidence, const float* cornerMass,
                                 float* mass) {
    const int n = blockIdx.x * blockDim.x + threadIdx.x;
    if (n < N) mass[n] = scaledNodeMass(baseMass[n], incOffset, incidence, cornerMass, n);
}

__global__ void boundaryKernel(const BoundaryEntry* entries, int n, unsigned* flags, glm::dvec3* targets) {
    const int k = blockIdx.x * blockDim.x + threadIdx.x;
    if (k >= n) return;
    flags[entries[k].node] = entries[k].flags;
    targets[entries[k].node] = entries[k].target;
}

__global__ void gatherKernel(const glm::dvec3* u, const int* nodes, int n, glm::dvec3* out) {
    const int k = blockIdx.x * blockDim.x + threadIdx.x;
    if (k < n) out[k] = u[nodes[k]];
}

/// The elastic force of element corner `c` (e·4 + k) in the current state.
__device__ inline glm::dvec3 cornerForce(const DeviceView& d, const StressSettings& st, int c) {
    const ElementData m = loadElement(d, c >> 2);
    const glm::ivec4 t = m.t;
    return glm::dvec3(elementForces(d.u[t.x], d.u[t.y], d.u[t.z], d.u[t.w], m.DmInv, m.V0, m.lame, st).f[c & 3]);
}

/// The elastic force on `node`: its corner of every incident element.
__device__ inline glm::dvec3 nodeReaction(const DeviceView& d, const StressSettings& st, int node) {
    glm::dvec3 f(0.0);
    for (int i = d.assembly.incOffset[node]; i < d.assembly.incOffset[node + 1]; ++i) f += cornerForce(d, st, d.assembly.incidence[i]);
    return f;
}

/// A warp's forces summed into `out->force` (every lane takes part).
__device__ inline void addWarpForce(DeviceSums* out, const glm::dvec3& f) {
    for (int a = 0; a < 3; ++a) {
        const double v = warpSum(f[a]);
        if (warpLeader() && v != 0) atomicAdd(&out->force[a], v);
    }
}

/// The elastic force on the held nodes: each node sums its corner of every incident element.
__global__ void reactionKernel(DeviceView d, StressSettings st, const int* nodes, int n, DeviceSums* out) {
    const int k = blockIdx.x * blockDim.x + threadIdx.x;
    addWarpForce(out, k < n ? nodeReaction(d, st, nodes[k]) : glm::dvec3(0.0));
}

__global__ void maxDisplacementKernel(const glm::dvec3* u, int N, DeviceSums* out) {
    const int n = blockIdx.x * blockDim.x + threadIdx.x;
    double m = n < N ? glm::dot(u[n], u[n]) : 0.0;
    for (int o = 16; o > 0; o >>= 1) m = fmax(m, __shfl_down_sync(0xffffffffu, m, o));
    if (warpLeader() && m > 0) atomicMax(&out->maxU2Bits, static_cast<unsigned long long>(__double_as_longlong(m)));
}

// ---- Tool contact (sphere_contact.h): a grid for the near test, one block for the rest -------

__global__ void contactNearKernel(ContactView v, const ContactTool* tool, const glm::dvec3* u) {
    waitForPrecedingKernel();
    letNextKernelStart();
    const int t = blockIdx.x * blockDim.x + threadIdx.x;
    if (t >= v.T || !tool->present || !(tool->radius > 0)) return;
    contactNear(v, *tool, u, t);
}

/// The rounds, the hold and the release in one block: a tool touches tens to hundreds of
/// triangles, and each phase needs the last one done (a block barrier, not a kernel boundary).
__global__ void contactBlockKernel(ContactView v, const ContactTool* toolp, const glm::dvec3* u, unsigned* flags, glm::dvec3* targets,
                                   DeviceSums* sums) {
    waitForPrecedingKernel();
    letNextKernelStart();
    const ContactTool tool = *toolp;
    if (sums && threadIdx.x == 0) { // the batch's read-back starts from zero (one graph node fewer)
        *sums = DeviceSums{};
        sums->criticalBits = sums->scaledBits = __float_as_uint(3.0e38f);
    }
    const int b = v.c->batch + 1, n = v.c->nearCount, prevHeld = v.c->heldCount[(b - 1) & 1];
    const int tid = threadIdx.x, T = blockDim.x;
    __syncthreads(); // everyone has read the counters
    if (tid == 0) v.c->heldCount[b & 1] = 0;
    __syncthreads();
    if (tool.present && tool.radius > 0 && n > 0) {
        for (int i = tid; i < n; i += T) contactReset(v, u, i);
        __syncthreads();
        for (int round = 0; round < 4; ++round) {
            if (tid == 0) v.c->any = 0;
            __syncthreads();
            for (int i = tid; i < n; i += T) contactRequest(v, tool, i);
            __syncthreads();
            const int any = *static_cast<volatile int*>(&v.c->any);
            __syncthreads(); // all have read it before the next round clears it
            if (!any) break;
            for (int i = tid; i < n; i += T) contactPick(v, i);
            __syncthreads();
            for (int i = tid; i < n; i += T) contactApply(v, i);
            __syncthreads();
        }
        for (int i = tid; i < n; i += T) contactHold(v, tool, u, flags, targets, i, b);
    }
    __syncthreads();
    for (int k = tid; k < prevHeld; k += T) contactRelease(v, flags, k, b);
    __syncthreads();
    if (tid == 0) {
        v.c->batch = b;
        v.c->nearCount = 0;
    }
}

/// A contact batch's read-back: the elastic force on the held nodes and the largest |u|.
__global__ void contactResultKernel(DeviceView d, StressSettings st, ContactView v, DeviceSums* out) {
    waitForPrecedingKernel();
    letNextKernelStart();
    const int k = blockIdx.x * blockDim.x + threadIdx.x;
    const int b = v.c->batch, held = v.c->heldCount[b & 1];
    if (k == 0) out->held = held;
    // A warp per held node, its lanes over the node's ~20 incident elements: the latency of one
    // element's force instead of twenty in a row (the grid has N/32 warps, far more than a tool
    // holds nodes; more held nodes than warps loop).
    const int lane = threadIdx.x & 31, warps = int((gridDim.x * blockDim.x) >> 5);
    glm::dvec3 f(0.0);
    for (int w = k >> 5; w < held; w += warps) {
        const int node = v.node[v.held[b & 1][w]];
        for (int i = d.assembly.incOffset[node] + lane; i < d.assembly.incOffset[node + 1]; i += 32) f += cornerForce(d, st, d.assembly.incidence[i]);
    }
    addWarpForce(out, f);
    double m = k < d.N ? glm::dot(d.u[k], d.u[k]) : 0.0;
    for (int o = 16; o > 0; o >>= 1) m = fmax(m, __shfl_down_sync(0xffffffffu, m, o));
    if (warpLeader() && m > 0) atomicMax(&out->maxU2Bits, static_cast<unsigned long long>(__double_as_longlong(m)));
}

class CudaBackend final : public FemBackend {
  public:
    const glm::dvec3* displacementBuffer() const override { return m_u.ptr; }
    bool displacementBufferOnDevice() const override { return true; }
    CudaBackend() {
        // The FEM's stream at the device's highest priority: its small batches are latency-bound
        // (the haptic force waits for them), and the ray caster's frames, launched on a normal
        // stream, would otherwise hold every SM for milliseconds at a time.
        int least = 0, greatest = 0;
        TREPHINE_CUDA(cudaDeviceGetStreamPriorityRange(&least, &greatest));
        TREPHINE_CUDA(cudaStreamCreateWithPriority(&m_stream, cudaStreamNonBlocking, greatest));
    }
    ~CudaBackend() override {
        for (auto& [k, g] : m_graphs) cudaGraphExecDestroy(g);
        for (auto& [k, g] : m_contactGraphs) cudaGraphExecDestroy(g);
        cudaFree(m_tool);
        cudaFreeHost(m_hostTool);
        cudaFreeHost(m_hostResult);
        for (cudaEvent_t e : m_slotDone)
            if (e) cudaEventDestroy(e);
        cudaFree(m_sums);
        cudaFreeHost(m_hostSums);
        cudaStreamDestroy(m_stream);
    }
    const char* name() const override { return "cuda"; }
    const char* stepLaunch() const override { return m_persistent ? "persistent" : m_overlap ? "kernels+pdl" : "kernels"; }

    void upload(const TledModel& m, const FemOptions& o) override {
        m_model = &m;
        m_opt = o;
        int dev = 0, major = 0;
        TREPHINE_CUDA(cudaGetDevice(&dev));
        TREPHINE_CUDA(cudaDeviceGetAttribute(&major, cudaDevAttrComputeCapabilityMajor, dev));
        m_overlap = o.overlapLaunches && major >= 9;
        int coop = 0;
        TREPHINE_CUDA(cudaDeviceGetAttribute(&coop, cudaDevAttrCooperativeLaunch, dev));
        m_persistent = o.persistentSteps && coop != 0;
        m_tets.upload(m.tets);
        m_element.upload(packElements(m));
        m_mass.upload(m.mass);
        m_incOffset.upload(m.incidenceOffset);
        m_incidence.upload(m.incidence);
        m_ellSlot.upload(o.assembly == Assembly::Ell ? m.ellSlot : std::vector<std::int32_t>{});
        m_slicedSlot.upload(o.assembly == Assembly::SlicedEll ? m.slicedSlot : std::vector<std::int32_t>{});
        m_sliceOffset.upload(m.sliceOffset);
        m_sliceWidth.upload(m.sliceWidth);
        const bool tiled = o.assembly == Assembly::Tiled;
        m_tileOffset.upload(tiled ? m.tileOffset : std::vector<std::int32_t>{});
        m_partialCornerOffset.upload(tiled ? m.partialCornerOffset : std::vector<std::int32_t>{});
        m_partialCorner.upload(tiled ? m.partialCorner : std::vector<std::int32_t>{});
        m_nodePartialOffset.upload(tiled ? m.nodePartialOffset : std::vector<std::int32_t>{});
        m_nodePartial.upload(tiled ? m.nodePartial : std::vector<std::int32_t>{});
        m_partial.allocate(tiled ? m.slotCount(Assembly::Tiled) : 0);
        const std::size_t N = m.restPositions.size(), E = m.tets.size();
        m_u.allocate(N);
        m_aux.allocate(N);
        m_nodeForce.allocate(o.assembly == Assembly::Atomic ? N : 0);
        m_nodeForce.zero();
        m_elemForce.allocate(o.assembly == Assembly::Gather ? E * 4 : 0);
        m_slots.allocate(o.assembly == Assembly::Ell || o.assembly == Assembly::SlicedEll ? m.slotCount(o.assembly) : 0);
        m_slots.zero(); // padding slots stay zero forever
        m_flags.upload(std::vector<unsigned>(N, kNodeFree));
        m_targets.upload(std::vector<glm::dvec3>(N, glm::dvec3(0)));
        m_ext.upload(std::vector<glm::vec3>(N, glm::vec3(0)));
        m_baseMass.upload(m.baseMass.empty() ? m.mass : m.baseMass);
        m_elementMass.upload(m.elementMass.empty() ? std::vector<float>(E, 0.0f) : m.elementMass);
        m_restStep.upload(m.elementCriticalStep);
        m_stepScale.upload(std::vector<float>(E, 1.0f));
        m_keptSteps.allocate(E);
        m_haveKeptSteps = false;
        if (m_persistent) switch (o.assembly) { // the occupancy query stays out of the graph captures
            case Assembly::Atomic: m_persistentGrid = persistentGrid<0>(int(E), int(N)); break;
            case Assembly::Gather: m_persistentGrid = persistentGrid<1>(int(E), int(N)); break;
            case Assembly::Ell: m_persistentGrid = persistentGrid<2>(int(E), int(N)); break;
            case Assembly::SlicedEll: m_persistentGrid = persistentGrid<3>(int(E), int(N)); break;
            case Assembly::Tiled: m_persistentGrid = persistentGrid<4>(int(E), int(N)); break;
            }
        // Only a mesh whose every element and node has its own resident thread runs persistent: a
        // larger one would hold every SM for the whole batch (a cooperative grid cannot share the
        // GPU with the renderer's kernels: the 500k brain's session drew 50 FPS against 62 with
        // two kernels a step), and its threads' loops were no faster than two kernels a step
        // (bench_fem --scene on the 500k brain, H100/H200, 2026-12-22). A test's block cap
        // forces the looping kernel.
        if (m_persistentGrid <= 0) m_persistent = false;
        m_cornerMass.allocate(E);
        for (int k = 0; k < 2; ++k) {
            m_snapU[k].allocate(N);
            m_snapAux[k].allocate(N);
        }
        if (!m_sums) TREPHINE_CUDA(cudaMalloc(&m_sums, 2 * sizeof(DeviceSums))); // two: guardPair
        if (!m_hostSums) TREPHINE_CUDA(cudaMallocHost(&m_hostSums, 2 * sizeof(DeviceSums)));
        clearGraphs();
    }
    void getMasses(std::vector<float>& out) override { m_mass.download(out, m_stream); }
    void saveSnapshot(Snapshot slot) override { copyState(m_u.ptr, m_aux.ptr, m_snapU[int(slot)].ptr, m_snapAux[int(slot)].ptr); }
    void restoreSnapshot(Snapshot slot) override { copyState(m_snapU[int(slot)].ptr, m_snapAux[int(slot)].ptr, m_u.ptr, m_aux.ptr); }
    GuardSums guard(const GuardQuery& q) override {
        queueGuard(q, m_sums);
        return guardSumsOf(readSums());
    }
    void guardPair(const GuardQuery& a, const GuardQuery& b, GuardSums& ra, GuardSums& rb) override {
        queueGuard(a, m_sums);
        queueGuard(b, m_sums + 1);
        TREPHINE_CUDA(cudaGetLastError());
        TREPHINE_CUDA(cudaMemcpyAsync(m_hostSums, m_sums, 2 * sizeof(DeviceSums), cudaMemcpyDeviceToHost, m_stream));
        TREPHINE_CUDA(cudaStreamSynchronize(m_stream));
        ra = guardSumsOf(m_hostSums[0]);
        rb = guardSumsOf(m_hostSums[1]);
    }
    void queueGuard(const GuardQuery& q, DeviceSums* sums) {
        const DeviceView d = view();
        const glm::dvec3* u = q.source < 0 ? m_u.ptr : m_snapU[q.source].ptr;
        const glm::dvec3* aux = q.source < 0 ? m_aux.ptr : m_snapAux[q.source].ptr;
        constexpr int B = 256;
        initSums<<<1, 1, 0, m_stream>>>(sums);
        guardNodeKernel<<<(d.N + B - 1) / B, B, 0, m_stream>>>(d, u, aux, q.probeTargets, q.dt, m_opt.integrator, sums);
        guardElementKernel<<<(d.E + B - 1) / B, B, 0, m_stream>>>(d, u, q.probeTargets, m_opt.stress, m_restStep.ptr, m_stepScale.ptr,
                                                                   q.keepElementSteps ? m_keptSteps.ptr : nullptr, sums);
        if (q.keepElementSteps) m_haveKeptSteps = true;
    }
    static GuardSums guardSumsOf(const DeviceSums& h) {
        GuardSums r;
        r.kinetic = h.kinetic;
        r.strain = h.strain;
        r.inverted = h.inverted;
        r.nonFinite = h.nonFinite;
        r.criticalStep = floatFromBits(h.criticalBits);
        r.scaledStep = floatFromBits(h.scaledBits);
        std::memcpy(&r.maxDisplacement2, &h.maxU2Bits, sizeof r.maxDisplacement2);
        return r;
    }
    MassScaling rescaleMasses(float target, bool wasScaled) override {
        MassScaling r;
        if (!m_haveKeptSteps) return r;
        const int E = int(m_model->tets.size()), N = int(m_model->restPositions.size());
        constexpr int B = 256;
        initSums<<<1, 1, 0, m_stream>>>(m_sums);
        rescaleKernel<<<(E + B - 1) / B, B, 0, m_stream>>>(E, m_keptSteps.ptr, target, m_elementMass.ptr, m_stepScale.ptr, m_cornerMass.ptr,
                                                           m_sums);
        const DeviceSums& h = readSums();
        r.addedKg = h.addedKg;
        r.scaledElements = h.scaled;
        // Straight into the masses the step graphs read (their pointer stays).
        if (r.scaledElements > 0 || wasScaled)
            scaledMassKernel<<<(N + B - 1) / B, B, 0, m_stream>>>(N, m_baseMass.ptr, m_incOffset.ptr, m_incidence.ptr, m_cornerMass.ptr,
                                                                  m_mass.ptr);
        return r;
    }
    void updateBoundary(const std::vector<BoundaryEntry>& entries) override {
        if (entries.empty()) return;
        m_entries.upload(entries, m_stream);
        constexpr int B = 128;
        const int n = int(entries.size());
        boundaryKernel<<<(n + B - 1) / B, B, 0, m_stream>>>(m_entries.ptr, n, m_flags.ptr, m_targets.ptr);
    }
    void getDisplacements(std::vector<glm::dvec3>& out) override { m_u.download(out, m_stream); }
    void gatherDisplacements(const std::vector<int>& nodes, std::vector<glm::dvec3>& out) override {
        out.resize(nodes.size());
        if (nodes.empty()) return;
        uploadIfChanged(m_gatherNodes, m_gatherList, nodes); // the surface: the same list every batch
        m_gathered.allocate(nodes.size());
        constexpr int B = 128;
        const int n = int(nodes.size());
        gatherKernel<<<(n + B - 1) / B, B, 0, m_stream>>>(m_u.ptr, m_gatherNodes.ptr, n, m_gathered.ptr);
        m_gathered.download(out, m_stream);
    }
    glm::dvec3 reactionForce(const std::vector<int>& nodes, double* maxDisplacement) override {
        const DeviceView d = view();
        constexpr int B = 128;
        initSums<<<1, 1, 0, m_stream>>>(m_sums);
        if (!nodes.empty()) {
            uploadIfChanged(m_heldNodes, m_heldList, nodes); // held nodes change only as the tool moves
            const int n = int(nodes.size());
            reactionKernel<<<(n + B - 1) / B, B, 0, m_stream>>>(d, m_opt.stress, m_heldNodes.ptr, n, m_sums);
        }
        if (maxDisplacement) maxDisplacementKernel<<<(d.N + 255) / 256, 256, 0, m_stream>>>(m_u.ptr, d.N, m_sums);
        const DeviceSums& h = readSums();
        if (maxDisplacement) {
            double m2 = 0;
            std::memcpy(&m2, &h.maxU2Bits, sizeof m2);
            *maxDisplacement = std::sqrt(m2);
        }
        return {h.force[0], h.force[1], h.force[2]};
    }
    void setContactSurface(const ContactSurface& cs) override {
        const std::size_t S = cs.node.size(), T = cs.tris.size();
        m_cTris.upload(cs.tris);
        m_cNode.upload(cs.node);
        m_cRest.upload(cs.restMm);
        m_cFixed.upload(cs.fixed);
        m_cP.allocate(S);
        m_cFrom.allocate(S);
        m_cReqKey.upload(std::vector<unsigned long long>(S, 0));
        m_cReqTri.upload(std::vector<int>(S, INT_MAX));
        m_cPushed.upload(std::vector<unsigned char>(S, 0));
        m_cClose.upload(std::vector<unsigned char>(S, 0));
        m_cHeldStamp.upload(std::vector<int>(S, -2));
        m_cClaimStamp.upload(std::vector<int>(S, -2));
        m_cHeld[0].allocate(S);
        m_cHeld[1].allocate(S);
        m_cNear.allocate(T);
        m_cNearPush.allocate(T);
        m_cNearKey.allocate(T);
        m_cCounters.upload(std::vector<ContactCounters>(1));
        if (!m_tool) TREPHINE_CUDA(cudaMalloc(&m_tool, sizeof(ContactTool)));
        if (!m_hostTool) TREPHINE_CUDA(cudaMallocHost(&m_hostTool, 2 * sizeof(ContactTool)));
        if (!m_hostResult) TREPHINE_CUDA(cudaMallocHost(&m_hostResult, 2 * sizeof(DeviceSums)));
        for (int k = 0; k < 2; ++k) {
            if (!m_slotDone[k]) TREPHINE_CUDA(cudaEventCreateWithFlags(&m_slotDone[k], cudaEventDisableTiming));
            m_hostTool[k] = ContactTool{};
            m_readSlot[k] = -1;
            m_readCount[k] = 0;
        }
        m_resultOf = -1;
        m_result = ContactResult{};
        TREPHINE_CUDA(cudaMemcpy(m_tool, m_hostTool, sizeof(ContactTool), cudaMemcpyHostToDevice));
        m_haveContact = true;
        clearContactGraphs();
    }
    void contactBatch(const ContactTool* tool, int n, const StepCoefficients& c, bool readBack) override {
        if (!m_haveContact) throw Error("FEM (cuda): a contact batch before the contact surface");
        // Two slots of pinned memory, alternating: the tool goes up from one and the result comes
        // back into it while the host fills the other (a batch may still be queued when the next
        // one's tool is written). The slot's last batch is done before it is reused (an event
        // never recorded counts as done).
        const int slot = m_slot;
        m_slot ^= 1;
        TREPHINE_CUDA(cudaEventSynchronize(m_slotDone[slot]));
        if (tool) m_hostTool[slot] = *tool; // the graph's first node copies it up
        launchCached(m_contactGraphs, std::make_tuple(tool != nullptr, n, c.dt, c.alpha, readBack, slot), [&] {
            const DeviceView d = view();
            const ContactView v = contactView();
            if (tool) {
                TREPHINE_CUDA(cudaMemcpyAsync(m_tool, m_hostTool + slot, sizeof(ContactTool), cudaMemcpyHostToDevice, m_stream));
                launchStepKernel(contactNearKernel, (v.T + 127) / 128, 128, v, static_cast<const ContactTool*>(m_tool),
                                 static_cast<const glm::dvec3*>(d.u));
                launchStepKernel(contactBlockKernel, 1, 512, v, static_cast<const ContactTool*>(m_tool), static_cast<const glm::dvec3*>(d.u),
                                 m_flags.ptr, m_targets.ptr, readBack ? m_sums : nullptr);
            }
            launchSteps(n, c);
            if (readBack) {
                if (!tool) initSums<<<1, 1, 0, m_stream>>>(m_sums);
                const int k = std::max(d.N, v.S);
                launchStepKernel(contactResultKernel, (k + 255) / 256, 256, d, m_opt.stress, v, m_sums);
                TREPHINE_CUDA(cudaMemcpyAsync(m_hostResult + slot, m_sums, sizeof(DeviceSums), cudaMemcpyDeviceToHost, m_stream));
            }
        });
        TREPHINE_CUDA(cudaEventRecord(m_slotDone[slot], m_stream));
        if (readBack) {
            m_readSlot[1] = m_readSlot[0];
            m_readSlot[0] = slot;
            m_readCount[slot] = ++m_readBacks;
        }
    }
    ContactResult contactResult() override { return resultOfSlot(m_readSlot[0]); }
    ContactResult contactResultBefore() override { return resultOfSlot(m_readSlot[1]); }
    /// The read-back in `slot` (waits for its batch); an empty result where none came yet (-1).
    ContactResult resultOfSlot(int slot) {
        if (slot < 0) return ContactResult{};
        if (m_readCount[slot] != m_resultOf) {
            TREPHINE_CUDA(cudaEventSynchronize(m_slotDone[slot]));
            const DeviceSums& h = m_hostResult[slot];
            m_result.force = glm::dvec3(h.force[0], h.force[1], h.force[2]);
            double m2 = 0;
            std::memcpy(&m2, &h.maxU2Bits, sizeof m2);
            m_result.maxDisplacementMm = std::sqrt(m2) * 1e3;
            m_result.heldNodes = h.held;
            m_resultOf = m_readCount[slot];
        }
        return m_result;
    }
    std::vector<int> heldNodes() override {
        if (!m_haveContact) return {};
        std::vector<ContactCounters> c;
        m_cCounters.download(c, m_stream);
        std::vector<int> slots, node, out;
        m_cHeld[c[0].batch & 1].download(slots, m_stream);
        m_cNode.download(node, m_stream);
        for (int k = 0; k < c[0].heldCount[c[0].batch & 1]; ++k) out.push_back(node[std::size_t(slots[std::size_t(k)])]);
        return out;
    }
    void getBoundary(std::vector<unsigned>& f, std::vector<glm::dvec3>& t) override {
        m_flags.download(f, m_stream);
        m_targets.download(t, m_stream);
    }
    // The per-batch traffic on the FEM's own stream: a plain cudaMemcpy would queue behind the
    // ray caster's frame on the default stream.
    void setMasses(const std::vector<float>& mass) override { m_mass.upload(mass, m_stream); }
    void setState(const FemState& s) override {
        m_u.upload(s.u, m_stream);
        m_aux.upload(s.aux, m_stream);
    }
    void getState(FemState& s) override {
        m_u.download(s.u, m_stream);
        m_aux.download(s.aux, m_stream);
    }
    void setBoundary(const std::vector<unsigned>& f, const std::vector<glm::dvec3>& t, const std::vector<glm::vec3>& e) override {
        m_flags.upload(f, m_stream);
        m_targets.upload(t, m_stream);
        m_ext.upload(e, m_stream);
    }
    void step(int n, const StepCoefficients& c) override {
        // Batches of up to 64 sub-steps per graph launch.
        while (n > 0) {
            const int batch = n >= 64 ? 64 : n;
            launchGraph(batch, c);
            n -= batch;
        }
    }
    void synchronize() override { TREPHINE_CUDA(cudaStreamSynchronize(m_stream)); }
    void elasticForces(std::vector<glm::vec3>& out) override {
        FemState s;
        getState(s);
        out.assign(s.u.size(), glm::vec3(0));
        for (std::size_t e = 0; e < m_model->tets.size(); ++e) {
            const glm::ivec4 t = m_model->tets[e];
            const ElementForces f = elementForces(s.u[std::size_t(t.x)], s.u[std::size_t(t.y)], s.u[std::size_t(t.z)],
                                                  s.u[std::size_t(t.w)], m_model->DmInv[e], m_model->volume[e],
                                                  m_model->lame[e], m_opt.stress);
            for (int a = 0; a < 4; ++a) out[std::size_t(t[a])] += f.f[a];
        }
    }

  private:
    static float floatFromBits(unsigned b) {
        float f;
        std::memcpy(&f, &b, sizeof f);
        return f;
    }
    /// The sums of the kernels queued since initSums: one small copy into pinned memory.
    const DeviceSums& readSums() {
        TREPHINE_CUDA(cudaGetLastError());
        TREPHINE_CUDA(cudaMemcpyAsync(m_hostSums, m_sums, sizeof(DeviceSums), cudaMemcpyDeviceToHost, m_stream));
        TREPHINE_CUDA(cudaStreamSynchronize(m_stream));
        return *m_hostSums;
    }
    /// A node list for a per-batch kernel, uploaded only when it differs from the last one.
    void uploadIfChanged(DeviceBuffer<int>& device, std::vector<int>& last, const std::vector<int>& nodes) {
        if (nodes == last && device.count == nodes.size()) return;
        device.upload(nodes, m_stream);
        last = nodes;
    }
    void copyState(const glm::dvec3* u, const glm::dvec3* aux, glm::dvec3* toU, glm::dvec3* toAux) {
        const std::size_t bytes = m_model->restPositions.size() * sizeof(glm::dvec3);
        TREPHINE_CUDA(cudaMemcpyAsync(toU, u, bytes, cudaMemcpyDeviceToDevice, m_stream));
        TREPHINE_CUDA(cudaMemcpyAsync(toAux, aux, bytes, cudaMemcpyDeviceToDevice, m_stream));
    }
    DeviceView view() {
        DeviceView d;
        d.tets = m_tets.ptr;
        d.element = m_element.ptr;
        d.mass = m_mass.ptr;
        d.assembly.incOffset = m_incOffset.ptr;
        d.assembly.incidence = m_incidence.ptr;
        d.assembly.ellSlot = m_ellSlot.ptr;
        d.assembly.slicedSlot = m_slicedSlot.ptr;
        d.assembly.sliceOffset = m_sliceOffset.ptr;
        d.assembly.sliceWidth = m_sliceWidth.ptr;
        d.flags = m_flags.ptr;
        d.targets = m_targets.ptr;
        d.ext = m_ext.ptr;
        d.u = m_u.ptr;
        d.aux = m_aux.ptr;
        d.assembly.nodeForce = m_nodeForce.ptr;
        d.assembly.elemForce = m_elemForce.ptr;
        d.assembly.matrix = m_slots.ptr;
        d.assembly.partial = m_partial.ptr;
        d.assembly.tileOffset = m_tileOffset.ptr;
        d.assembly.partialCornerOffset = m_partialCornerOffset.ptr;
        d.assembly.partialCorner = m_partialCorner.ptr;
        d.assembly.nodePartialOffset = m_nodePartialOffset.ptr;
        d.assembly.nodePartial = m_nodePartial.ptr;
        d.assembly.ellWidth = m_model->ellWidth;
        d.E = int(m_model->tets.size());
        d.N = int(m_model->restPositions.size());
        d.assembly.N = d.N;
        return d;
    }
    template <int A> void launchStep(const DeviceView& d, const StepCoefficients& c) {
        constexpr int B = 256, BE = A == int(Assembly::Tiled) ? kTileElements : B; // Tiled: a block per tile
        launchStepKernel(elementKernel<A>, (d.E + BE - 1) / BE, BE, d, m_opt.stress);
        launchStepKernel(nodeKernel<A>, (d.N + B - 1) / B, B, d, c, m_opt.integrator);
    }
    /// A batch's kernel, overlapping the one before it (programmatic dependent launch) where the
    /// options ask for it and the device has it (sm_90). Each such kernel waits for the one
    /// before it (waitForPrecedingKernel) before it reads anything a batch writes.
    template <class... P, class... Args> void launchStepKernel(void (*kernel)(P...), int grid, int block, Args&&... args) {
        cudaLaunchAttribute at{};
        at.id = cudaLaunchAttributeProgrammaticStreamSerialization;
        at.val.programmaticStreamSerializationAllowed = 1;
        launchWith(at, m_overlap, kernel, grid, block, std::forward<Args>(args)...);
    }
    /// `kernel` on the FEM's stream, with the launch attribute `at` where `use` says.
    template <class... P, class... Args>
    void launchWith(const cudaLaunchAttribute& at, bool use, void (*kernel)(P...), int grid, int block, Args&&... args) {
        cudaLaunchConfig_t cfg{};
        cfg.gridDim = dim3(unsigned(grid));
        cfg.blockDim = dim3(unsigned(block));
        cfg.stream = m_stream;
        cudaLaunchAttribute attrs[1] = {at};
        cfg.attrs = attrs;
        cfg.numAttrs = use ? 1 : 0;
        TREPHINE_CUDA(cudaLaunchKernelEx(&cfg, kernel, std::forward<Args>(args)...));
    }
    /// The cooperative grid for persistentStepsKernel<A>: one thread per element (and node) where
    /// that many blocks can be resident at once, else 0 (two kernels a step instead); a test's
    /// block cap makes a smaller grid whose threads loop.
    template <int A> int persistentGrid(int E, int N) {
        constexpr int B = kPersistentBlock;
        int perSm = 0, sms = 0, dev = 0;
        TREPHINE_CUDA(cudaGetDevice(&dev));
        TREPHINE_CUDA(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, dev));
        TREPHINE_CUDA(cudaOccupancyMaxActiveBlocksPerMultiprocessor(&perSm, persistentStepsKernel<A>, B, 0));
        const int want = (std::max(E, N) + B - 1) / B;
        if (want > perSm * sms && m_opt.persistentBlockCap <= 0) return 0; // does not fit resident: kernels (see upload)
        int grid = std::min(want, perSm * sms);
        if (m_opt.persistentBlockCap > 0) grid = std::min(grid, m_opt.persistentBlockCap);
        return std::max(1, grid);
    }
    template <int A> void launchPersistent(const DeviceView& d, int n, const StepCoefficients& c) {
        cudaLaunchAttribute at{};
        at.id = cudaLaunchAttributeCooperative;
        at.val.cooperative = 1;
        launchWith(at, true, persistentStepsKernel<A>, m_persistentGrid, kPersistentBlock, d, m_opt.stress, c, m_opt.integrator, n);
    }
    void launchSteps(int n, const StepCoefficients& c) {
        const DeviceView d = view();
        if (m_persistent && n > 0) {
            switch (m_opt.assembly) {
            case Assembly::Atomic: launchPersistent<0>(d, n, c); break;
            case Assembly::Gather: launchPersistent<1>(d, n, c); break;
            case Assembly::Ell: launchPersistent<2>(d, n, c); break;
            case Assembly::SlicedEll: launchPersistent<3>(d, n, c); break;
            case Assembly::Tiled: launchPersistent<4>(d, n, c); break;
            }
            return;
        }
        for (int i = 0; i < n; ++i) switch (m_opt.assembly) {
            case Assembly::Atomic: launchStep<0>(d, c); break;
            case Assembly::Gather: launchStep<1>(d, c); break;
            case Assembly::Ell: launchStep<2>(d, c); break;
            case Assembly::SlicedEll: launchStep<3>(d, c); break;
            case Assembly::Tiled: launchStep<4>(d, c); break;
            }
    }
    void launchGraph(int n, const StepCoefficients& c) {
        launchCached(m_graphs, std::make_tuple(n, c.dt, c.alpha), [&] { launchSteps(n, c); });
    }
    /// Launches the graph cached under `key` in `graphs`, capturing what `record` queues on the
    /// FEM's stream the first time.
    template <class Graphs, class Key, class Record> void launchCached(Graphs& graphs, const Key& key, Record&& record) {
        auto it = graphs.find(key);
        if (it == graphs.end()) {
            cudaGraph_t g = nullptr;
            cudaGraphExec_t exec = nullptr;
            TREPHINE_CUDA(cudaStreamBeginCapture(m_stream, cudaStreamCaptureModeThreadLocal));
            try {
                record();
                TREPHINE_CUDA(cudaStreamEndCapture(m_stream, &g));
                TREPHINE_CUDA(cudaGraphInstantiate(&exec, g, 0));
            } catch (const Error& e) {
                // A driver that cannot capture a cooperative or an overlapped launch into a graph: end
                // the capture, say so once, and capture the plainer launches instead.
                if (g) cudaGraphDestroy(g);
                cudaGraph_t partial = nullptr;
                cudaStreamEndCapture(m_stream, &partial);
                if (partial) cudaGraphDestroy(partial);
                cudaGetLastError();
                if (m_persistent) { // first without the cooperative kernel, then without overlap
                    std::fprintf(stderr, "FEM (cuda): a cooperative step kernel could not be captured (%s); launching the steps as kernels\n",
                                 e.what());
                    m_persistent = false;
                } else if (m_overlap) {
                    std::fprintf(stderr, "FEM (cuda): overlapped kernel launches could not be captured (%s); launching them one after another\n",
                                 e.what());
                    m_overlap = false;
                } else {
                    throw;
                }
                launchCached(graphs, key, std::forward<Record>(record));
                return;
            }
            cudaGraphDestroy(g);
            it = graphs.emplace(key, exec).first;
        }
        TREPHINE_CUDA(cudaGraphLaunch(it->second, m_stream));
    }
    void clearGraphs() {
        for (auto& [k, g] : m_graphs) cudaGraphExecDestroy(g);
        m_graphs.clear();
        clearContactGraphs();
    }
    void clearContactGraphs() {
        for (auto& [k, g] : m_contactGraphs) cudaGraphExecDestroy(g);
        m_contactGraphs.clear();
    }
    ContactView contactView() {
        ContactView v;
        v.tris = m_cTris.ptr;
        v.node = m_cNode.ptr;
        v.restMm = m_cRest.ptr;
        v.fixed = m_cFixed.ptr;
        v.T = int(m_cTris.count);
        v.S = int(m_cNode.count);
        v.p = m_cP.ptr;
        v.from = m_cFrom.ptr;
        v.reqKey = m_cReqKey.ptr;
        v.reqTri = m_cReqTri.ptr;
        v.pushed = m_cPushed.ptr;
        v.close = m_cClose.ptr;
        v.heldStamp = m_cHeldStamp.ptr;
        v.claimStamp = m_cClaimStamp.ptr;
        v.held[0] = m_cHeld[0].ptr;
        v.held[1] = m_cHeld[1].ptr;
        v.nearList = m_cNear.ptr;
        v.nearPush = m_cNearPush.ptr;
        v.nearKey = m_cNearKey.ptr;
        v.c = m_cCounters.ptr;
        return v;
    }

    const TledModel* m_model = nullptr;
    FemOptions m_opt;
    bool m_overlap = false; ///< step kernels launched with programmatic dependent launch
    bool m_persistent = false; ///< a batch's steps as one cooperative kernel (FemOptions::persistentSteps)
    int m_persistentGrid = 0;  ///< its grid, chosen at the first launch
    static constexpr int kPersistentBlock = 128;
    cudaStream_t m_stream{};
    std::map<std::tuple<int, float, float>, cudaGraphExec_t> m_graphs;
    DeviceBuffer<glm::ivec4> m_tets;
    DeviceBuffer<float4> m_element; ///< loadElement's layout
    DeviceBuffer<float> m_mass;
    DeviceBuffer<std::int32_t> m_incOffset, m_incidence, m_ellSlot, m_slicedSlot, m_sliceOffset, m_sliceWidth;
    DeviceBuffer<std::int32_t> m_tileOffset, m_partialCornerOffset, m_partialCorner, m_nodePartialOffset, m_nodePartial; ///< Tiled
    DeviceBuffer<glm::vec3> m_partial; ///< Tiled: one force per (tile, node)
    DeviceBuffer<unsigned> m_flags;
    DeviceBuffer<glm::dvec3> m_targets, m_u, m_aux;
    DeviceBuffer<glm::vec3> m_ext, m_nodeForce, m_elemForce, m_slots;
    // Guards: the element steps at rest, dynamic mass scaling's state, the snapshots, the sums.
    DeviceBuffer<float> m_baseMass, m_elementMass, m_restStep, m_stepScale, m_keptSteps, m_cornerMass;
    bool m_haveKeptSteps = false;
    DeviceBuffer<glm::dvec3> m_snapU[2], m_snapAux[2], m_gathered;
    DeviceBuffer<BoundaryEntry> m_entries;
    DeviceBuffer<int> m_gatherNodes, m_heldNodes;
    std::vector<int> m_gatherList, m_heldList; ///< what those hold
    DeviceSums* m_sums = nullptr;
    DeviceSums* m_hostSums = nullptr;
    // Tool contact: the surface, its scratch, the tool (pinned on the host, copied up by the
    // batch's graph), the batch graphs and the last read-back.
    DeviceBuffer<glm::ivec3> m_cTris;
    DeviceBuffer<int> m_cNode, m_cReqTri, m_cHeldStamp, m_cClaimStamp, m_cHeld[2], m_cNear;
    DeviceBuffer<glm::dvec3> m_cRest, m_cP, m_cFrom, m_cNearPush;
    DeviceBuffer<unsigned char> m_cFixed, m_cPushed, m_cClose;
    DeviceBuffer<unsigned long long> m_cReqKey, m_cNearKey;
    DeviceBuffer<ContactCounters> m_cCounters;
    ContactTool* m_tool = nullptr;
    ContactTool* m_hostTool = nullptr; ///< two slots (pinned)
    DeviceSums* m_hostResult = nullptr; ///< two slots (pinned): each batch's read-back
    cudaEvent_t m_slotDone[2] = {nullptr, nullptr};
    int m_slot = 0;
    int m_readSlot[2] = {-1, -1}; ///< the slots of the last read-back and of the one before
    long long m_readCount[2] = {0, 0}, m_readBacks = 0, m_resultOf = -1; ///< which read-back m_result holds
    bool m_haveContact = false;
    ContactResult m_result;
    std::map<std::tuple<bool, int, float, float, bool, int>, cudaGraphExec_t> m_contactGraphs;
};

} // namespace

bool cudaBackendAvailable() {
    int n = 0;
    return cudaGetDeviceCount(&n) == cudaSuccess && n > 0;
}

std::string cudaDeviceName() {
    if (!cudaBackendAvailable()) return "none (no CUDA device)";
    cudaDeviceProp p{};
    cudaGetDeviceProperties(&p, 0);
    return p.name;
}

std::unique_ptr<FemBackend> makeCudaBackend() {
    if (!cudaBackendAvailable()) return nullptr;
    return std::make_unique<CudaBackend>();
}

} // namespace trephine::fem
