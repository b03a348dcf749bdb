// SPDX-License-Identifier: GPL-2.0-or-later
// The CUDA backend of the TLED solver: the same tled_kernels.h functions the CPU backend runs,
// one thread per element and one per node, with the four race-free assembly methods. Sub-steps
// are batched into CUDA graphs so that small meshes are not dominated by launch overhead.
#include <cuda_runtime.h>

#include <map>
#include <string>
#include <tuple>

#include "simulation/core/cuda_buffer.h"
#include "simulation/fem/tled.h"

namespace trephine::fem {
namespace {

using cuda::DeviceBuffer;

struct DeviceView {
    const glm::ivec4* __restrict__ tets;
    const glm::mat3* __restrict__ DmInv;
    const float* __restrict__ volume;
    const Lame* __restrict__ lame;
    const float* __restrict__ mass;
    const unsigned* __restrict__ flags;
    const glm::dvec3* __restrict__ targets;
    const glm::vec3* __restrict__ ext;
    glm::dvec3* u;
    glm::dvec3* aux;
    AssemblyView assembly; ///< the scatter/gather's storage (tled_kernels.h)
    int E, N;
};

template <int A> __global__ void elementKernel(DeviceView d, StressSettings st) {
    const int e = blockIdx.x * blockDim.x + threadIdx.x;
    if (e >= d.E) return;
    const glm::ivec4 t = d.tets[e];
    scatterElementForces<A>(d.assembly, e, t,
                            elementForces(d.u[t.x], d.u[t.y], d.u[t.z], d.u[t.w], d.DmInv[e], d.volume[e], d.lame[e], st));
}

template <int A> __global__ void nodeKernel(DeviceView d, StepCoefficients c, Integrator integ) {
    const int n = blockIdx.x * blockDim.x + threadIdx.x;
    if (n >= d.N) return;
    const glm::vec3 f = gatherNodeForce<A>(d.assembly, n);
    glm::dvec3 x = d.u[n], aux = d.aux[n];
    nodeUpdate(x, aux, f + d.ext[n], d.mass[n], d.flags[n], d.targets[n], c, integ);
    d.u[n] = x;
    d.aux[n] = aux;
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
        cudaStreamDestroy(m_stream);
    }
    const char* name() const override { return "cuda"; }

    void upload(const TledModel& m, const FemOptions& o) override {
        m_model = &m;
        m_opt = o;
        m_tets.upload(m.tets);
        m_DmInv.upload(m.DmInv);
        m_volume.upload(m.volume);
        m_lame.upload(m.lame);
        m_mass.upload(m.mass);
        m_incOffset.upload(m.incidenceOffset);
        m_incidence.upload(m.incidence);
        m_ellSlot.upload(o.assembly == Assembly::Ell ? m.ellSlot : std::vector<std::int32_t>{});
        m_slicedSlot.upload(o.assembly == Assembly::SlicedEll ? m.slicedSlot : std::vector<std::int32_t>{});
        m_sliceOffset.upload(m.sliceOffset);
        m_sliceWidth.upload(m.sliceWidth);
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
        clearGraphs();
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
    DeviceView view() {
        DeviceView d;
        d.tets = m_tets.ptr;
        d.DmInv = m_DmInv.ptr;
        d.volume = m_volume.ptr;
        d.lame = m_lame.ptr;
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
        d.assembly.ellWidth = m_model->ellWidth;
        d.E = int(m_model->tets.size());
        d.N = int(m_model->restPositions.size());
        d.assembly.N = d.N;
        return d;
    }
    template <int A> void launchStep(const DeviceView& d, const StepCoefficients& c) {
        constexpr int B = 256;
        elementKernel<A><<<(d.E + B - 1) / B, B, 0, m_stream>>>(d, m_opt.stress);
        nodeKernel<A><<<(d.N + B - 1) / B, B, 0, m_stream>>>(d, c, m_opt.integrator);
    }
    void launchSteps(int n, const StepCoefficients& c) {
        const DeviceView d = view();
        for (int i = 0; i < n; ++i) switch (m_opt.assembly) {
            case Assembly::Atomic: launchStep<0>(d, c); break;
            case Assembly::Gather: launchStep<1>(d, c); break;
            case Assembly::Ell: launchStep<2>(d, c); break;
            case Assembly::SlicedEll: launchStep<3>(d, c); break;
            }
    }
    void launchGraph(int n, const StepCoefficients& c) {
        const auto key = std::make_tuple(n, c.dt, c.alpha);
        auto it = m_graphs.find(key);
        if (it == m_graphs.end()) {
            cudaGraph_t g;
            TREPHINE_CUDA(cudaStreamBeginCapture(m_stream, cudaStreamCaptureModeThreadLocal));
            launchSteps(n, c);
            TREPHINE_CUDA(cudaStreamEndCapture(m_stream, &g));
            cudaGraphExec_t exec;
            TREPHINE_CUDA(cudaGraphInstantiate(&exec, g, 0));
            cudaGraphDestroy(g);
            it = m_graphs.emplace(key, exec).first;
        }
        TREPHINE_CUDA(cudaGraphLaunch(it->second, m_stream));
    }
    void clearGraphs() {
        for (auto& [k, g] : m_graphs) cudaGraphExecDestroy(g);
        m_graphs.clear();
    }

    const TledModel* m_model = nullptr;
    FemOptions m_opt;
    cudaStream_t m_stream{};
    std::map<std::tuple<int, float, float>, cudaGraphExec_t> m_graphs;
    DeviceBuffer<glm::ivec4> m_tets;
    DeviceBuffer<glm::mat3> m_DmInv;
    DeviceBuffer<float> m_volume, m_mass;
    DeviceBuffer<Lame> m_lame;
    DeviceBuffer<std::int32_t> m_incOffset, m_incidence, m_ellSlot, m_slicedSlot, m_sliceOffset, m_sliceWidth;
    DeviceBuffer<unsigned> m_flags;
    DeviceBuffer<glm::dvec3> m_targets, m_u, m_aux;
    DeviceBuffer<glm::vec3> m_ext, m_nodeForce, m_elemForce, m_slots;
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
