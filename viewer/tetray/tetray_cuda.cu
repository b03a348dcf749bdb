// SPDX-License-Identifier: GPL-2.0-or-later
// The CUDA backend of the tetrahedral ray caster: the kernels of tetray_kernels.h and
// straight_kernels.h, the volume in a 3D texture (hardware trilinear filtering), the mesh in
// flat device arrays, deformed positions from a host upload or straight from the FEM's device
// displacement buffer.
#include <cuda_runtime.h>

#include <optional>
#include <string>
#include <vector>

#include "simulation/core/cuda_buffer.h"
#include "viewer/tetray/tetray.h"

namespace trephine::tetray {
namespace {

using cuda::DeviceBuffer;

/// Hardware-filtered sampling; the host branch exists only so the HD templates compile.
struct TextureVolume {
    cudaTextureObject_t tex = 0;
    __host__ __device__ float operator()(const glm::vec3& p) const {
#if defined(__CUDA_ARCH__)
        return tex3D<float>(tex, p.x + 0.5f, p.y + 0.5f, p.z + 0.5f);
#else
        (void)p;
        return 0.0f;
#endif
    }
};

struct Texture3D {
    cudaArray_t array = nullptr;
    cudaTextureObject_t tex = 0;
    glm::ivec3 dims{0};
    ~Texture3D() { reset(); }
    void reset() {
        if (tex) cudaDestroyTextureObject(tex);
        if (array) cudaFreeArray(array);
        tex = 0;
        array = nullptr;
    }
    void upload(const float* src, const glm::ivec3& d, bool fromDevice) {
        if (d != dims || !array) {
            reset();
            const cudaChannelFormatDesc fmt = cudaCreateChannelDesc<float>();
            cuda::checkDeviceFits(std::size_t(d.x) * std::size_t(d.y) * std::size_t(d.z) * sizeof(float), "the volume texture");
            TREPHINE_CUDA(cudaMalloc3DArray(&array, &fmt, make_cudaExtent(std::size_t(d.x), std::size_t(d.y), std::size_t(d.z))));
            cudaResourceDesc res{};
            res.resType = cudaResourceTypeArray;
            res.res.array.array = array;
            cudaTextureDesc td{};
            td.addressMode[0] = td.addressMode[1] = td.addressMode[2] = cudaAddressModeClamp;
            td.filterMode = cudaFilterModeLinear;
            td.readMode = cudaReadModeElementType;
            td.normalizedCoords = 0;
            TREPHINE_CUDA(cudaCreateTextureObject(&tex, &res, &td, nullptr));
            dims = d;
        }
        cudaMemcpy3DParms cp{};
        cp.srcPtr = make_cudaPitchedPtr(const_cast<float*>(src), std::size_t(d.x) * sizeof(float), std::size_t(d.x), std::size_t(d.y));
        cp.dstArray = array;
        cp.extent = make_cudaExtent(std::size_t(d.x), std::size_t(d.y), std::size_t(d.z));
        cp.kind = fromDevice ? cudaMemcpyDeviceToDevice : cudaMemcpyHostToDevice;
        TREPHINE_CUDA(cudaMemcpy3D(&cp));
    }
};

__global__ void tetAKernel(MeshView m, const glm::mat3* restA, glm::mat3* tetA) {
    const int t = int(blockIdx.x * blockDim.x + threadIdx.x);
    if (t < m.tetCount) tetA[t] = tetAffine(m, t, restA[t]);
}

__global__ void vertAKernel(int nv, const glm::mat3* tetA, const float* w, const int* off, const int* inc, glm::mat3* vertA) {
    const int v = int(blockIdx.x * blockDim.x + threadIdx.x);
    if (v < nv) vertA[v] = vertexAffine(tetA, w, off, inc, v);
}

/// One block of threads per boundary face, striding over the face's bounding box.
__global__ void rasterKernel(MeshView m, Camera cam, int slotCount, int arbitrary, std::uint64_t* layers) {
    const int f = int(blockIdx.x);
    if (f < m.boundaryCount) rasterizeBoundaryFace(m, cam, f, slotCount, arbitrary, layers, int(threadIdx.x), int(blockDim.x));
}

struct Counters {
    unsigned long long traced, skipped, tets, samples;
};

template <int SR, int SG, int MODE>
__global__ void __launch_bounds__(128, (SR ? 2 : 4)) renderKernel(MeshView m, TextureVolume vol, TransferView tf, Params p, Camera cam, const std::uint64_t* layers,
                             const float* opaque, glm::vec4* rgba, float* depth, Counters* counters) {
    const int x = int(blockIdx.x * blockDim.x + threadIdx.x), y = int(blockIdx.y * blockDim.y + threadIdx.y);
    if (x >= cam.width || y >= cam.height) return;
    const int pix = y * cam.width + x;
    rgba[pix] = glm::vec4(0.0f);
    depth[pix] = 3.0e38f;
    const std::uint64_t first = layers[pix];
    if (first == kEmptyLayer) return;
    const float maxDepth = opaque ? opaque[pix] : 3.0e38f;
    if (orderedBitsToFloat(std::uint32_t(first >> 32)) >= maxDepth) {
        atomicAdd(&counters->skipped, 1ull);
        return;
    }
    const PixelResult r = renderPixel<TextureVolume, SR, SG, MODE>(m, vol, tf, p, cam, layers, x, y, maxDepth);
    rgba[pix] = r.rgba;
    depth[pix] = r.depth;
    atomicAdd(&counters->traced, 1ull);
    atomicAdd(&counters->tets, (unsigned long long)r.tets);
    atomicAdd(&counters->samples, (unsigned long long)r.samples);
}

template <class Map>
__global__ void straightKernel(Map map, TextureVolume vol, TransferView tf, Params p, Camera cam, glm::vec3 bmin, glm::vec3 bmax,
                               float worldStep, glm::vec4* rgba, float* depth, Counters* counters) {
    const int x = int(blockIdx.x * blockDim.x + threadIdx.x), y = int(blockIdx.y * blockDim.y + threadIdx.y);
    if (x >= cam.width || y >= cam.height) return;
    const PixelResult r = renderStraightPixel(map, vol, tf, p, cam, bmin, bmax, worldStep, x, y, 3.0e38f);
    rgba[y * cam.width + x] = r.rgba;
    depth[y * cam.width + x] = r.depth;
    atomicAdd(&counters->samples, (unsigned long long)r.samples);
}

__global__ void resampleKernel(MeshView m, TextureVolume vol, GridGeometry g, float* grid) {
    const int t = int(blockIdx.x * blockDim.x + threadIdx.x);
    if (t < m.tetCount) resampleTet(m, vol, t, g, grid);
}

class CudaRenderer final : public Renderer {
  public:
    CudaRenderer() {
        TREPHINE_CUDA(cudaEventCreate(&m_start));
        TREPHINE_CUDA(cudaEventCreate(&m_stop));
        m_counters.allocate(1);
    }
    ~CudaRenderer() override {
        cudaEventDestroy(m_start);
        cudaEventDestroy(m_stop);
    }
    const char* name() const override { return "cuda"; }
    void setMesh(const PreparedMesh& mesh) override {
        m_rest.upload(mesh.rest);
        m_vol.upload(mesh.vol);
        m_tets.upload(mesh.tets);
        m_nb.upload(mesh.nb);
        m_volToBary.upload(mesh.volToBary);
        m_restA.upload(mesh.restA);
        m_restVolume.upload(mesh.restVolume);
        m_bfaces.upload(mesh.bfaces);
        m_incOffset.upload(mesh.incOffset);
        m_incTets.upload(mesh.incTets);
        m_tetA.allocate(mesh.tets.size());
        m_vertA.allocate(mesh.rest.size());
        m_nt = int(mesh.tets.size());
        m_nv = int(mesh.rest.size());
        m_nbf = int(mesh.bfaces.size());
        m_usePositions = false;
        m_disp = nullptr;
        m_classifier.setMesh(mesh);
        m_uploadedScales = ~0u;
    }
    void setVolume(const std::vector<float>& voxels, const glm::ivec3& dims) override {
        if (std::size_t(dims.x) * std::size_t(dims.y) * std::size_t(dims.z) != voxels.size())
            throw Error("tetray: volume size does not match its dimensions");
        m_volume.upload(voxels.data(), dims, false);
        m_classifier.setVolume(voxels, dims);
        m_uploadedScales = ~0u;
    }
    void setTransferFunction(const TransferFunction& tf) override {
        const std::vector<glm::vec4> t = tf.table();
        m_table.upload(t);
        m_hostTable = t;
        m_tfSize = int(t.size());
        m_lo = tf.lo();
        m_hi = tf.hi();
    }
    void setStyles(const std::optional<StyleView>& styles) override {
        // The sphere maps and the style table go to device memory once; the lookup is the CPU
        // backend's own (tetray_kernels.h, bilinear in code, not in the texture unit), so both
        // backends shade a styled sample alike.
        m_styles.reset();
        if (!styles) return;
        const StyleView& s = *styles;
        if (!s.maps || !s.lut || s.mapSize < 2 || s.count < 1 || s.lutSize < 2 || !(s.hi > s.lo))
            throw Error("tetray: a style view needs sphere maps (at least 2x2, one or more), a table of two or more entries and hi > lo");
        m_styleMaps.upload(std::vector<glm::vec4>(s.maps, s.maps + std::size_t(s.count) * std::size_t(s.mapSize) * std::size_t(s.mapSize)));
        m_styleLut.upload(std::vector<glm::vec4>(s.lut, s.lut + s.lutSize));
        StyleView d = s;
        d.maps = m_styleMaps.ptr;
        d.lut = m_styleLut.ptr;
        m_styles = d;
    }
    /// The transfer function, with the styles (device copies, this frame's eye basis) where set.
    TransferView transferView(const Camera& cam) {
        TransferView tf{m_table.ptr, m_tfSize, m_lo, m_hi};
        if (m_styles) {
            StyleView sv = *m_styles;
            sv.eyeRight = cam.right;
            sv.eyeUp = cam.up;
            sv.eyeBack = -cam.forward;
            m_styleView.upload(std::vector<StyleView>(1, sv));
            tf.styles = m_styleView.ptr;
        }
        return tf;
    }
    void setPositions(const std::vector<glm::vec3>& world) override {
        if (int(world.size()) != m_nv) throw Error("tetray: positions do not match the mesh's vertices");
        m_positions.upload(world);
        m_usePositions = true;
        m_disp = nullptr;
    }
    void setDisplacementBuffer(const glm::dvec3* u, double scale) override {
        m_disp = u;
        m_dispScale = scale;
        m_usePositions = false;
    }
    MeshView view() const {
        MeshView m;
        m.rest = m_rest.ptr;
        m.positions = m_usePositions ? m_positions.ptr : nullptr;
        m.disp = m_disp;
        m.dispScale = m_dispScale;
        m.vol = m_vol.ptr;
        m.tets = m_tets.ptr;
        m.nb = m_nb.ptr;
        m.volToBary = m_volToBary.ptr;
        m.tetA = m_tetA.ptr;
        m.bfaces = m_bfaces.ptr;
        m.boundaryCount = m_nbf;
        m.tetCount = m_nt;
        m.vertexCount = m_nv;
        return m;
    }
    void render(const Camera& cam, const Params& p, Image& out, const std::vector<float>* opaque) override {
        if (!m_nt) throw Error("tetray: no mesh set");
        if (!m_volume.tex) throw Error("tetray: no volume set");
        if (!m_tfSize) throw Error("tetray: no transfer function set");
        const int npix = cam.width * cam.height;
        const int slotCount = p.arbitraryOrientation ? 2 * p.layers : p.layers;
        m_layers.allocate(std::size_t(slotCount) * std::size_t(npix));
        m_rgba.allocate(std::size_t(npix));
        m_depth.allocate(std::size_t(npix));
        if (opaque) {
            m_opaque.upload(*opaque);
        }
        MeshView m = view();
        const TransferView tf = transferView(cam); // before the frame's kernels (a small synchronous copy)
        // Under styles the colours come from the style table: no classifier scales (as on the CPU).
        if (const std::vector<float>* sc = m_styles ? nullptr : m_classifier.scales(m_hostTable, m_lo, m_hi, p)) {
            if (m_uploadedScales != m_classifier.version()) {
                m_tetStep.upload(*sc);
                m_uploadedScales = m_classifier.version();
            }
            m.tetStep = m_tetStep.ptr;
        }
        TREPHINE_CUDA(cudaMemset(m_counters.ptr, 0, sizeof(Counters)));
        TREPHINE_CUDA(cudaEventRecord(m_start));
        tetAKernel<<<(m_nt + 255) / 256, 256>>>(m, m_restA.ptr, m_tetA.ptr);
        if (p.smoothGradient) {
            vertAKernel<<<(m_nv + 255) / 256, 256>>>(m_nv, m_tetA.ptr, m_restVolume.ptr, m_incOffset.ptr, m_incTets.ptr, m_vertA.ptr);
            m.vertA = m_vertA.ptr;
        }
        TREPHINE_CUDA(cudaMemsetAsync(m_layers.ptr, 0xff, std::size_t(slotCount) * std::size_t(npix) * sizeof(std::uint64_t)));
        rasterKernel<<<m_nbf, 32>>>(m, cam, slotCount, p.arbitraryOrientation, m_layers.ptr);
        const dim3 block(16, 8), grid((cam.width + 15) / 16, (cam.height + 7) / 8);
        // One specialisation per (smooth ray, smooth gradients, mode): the Basic kernel carries
        // none of the smooth paths' state (255 registers and spills when all share one kernel).
        const TextureVolume tv{m_volume.tex};
        const float* op = opaque ? m_opaque.ptr : nullptr;
        const int key = (p.smoothRay ? 4 : 0) | (p.smoothGradient ? 2 : 0) | (p.mode == Mode::Isosurface ? 1 : 0);
#define TETRAY_LAUNCH(SR, SG, MODE) \
    renderKernel<SR, SG, MODE><<<grid, block>>>(m, tv, tf, p, cam, m_layers.ptr, op, m_rgba.ptr, m_depth.ptr, m_counters.ptr)
        switch (key) {
        case 0: TETRAY_LAUNCH(0, 0, 0); break;
        case 1: TETRAY_LAUNCH(0, 0, 1); break;
        case 2: TETRAY_LAUNCH(0, 1, 0); break;
        case 3: TETRAY_LAUNCH(0, 1, 1); break;
        case 4: TETRAY_LAUNCH(1, 0, 0); break;
        case 5: TETRAY_LAUNCH(1, 0, 1); break;
        case 6: TETRAY_LAUNCH(1, 1, 0); break;
        default: TETRAY_LAUNCH(1, 1, 1); break;
        }
#undef TETRAY_LAUNCH
        const Counters c = finishFrame(cam, out);
        out.pixelsTraced = (long long)c.traced;
        out.pixelsSkipped = (long long)c.skipped;
        out.tetsPerTracedRay = c.traced ? double(c.tets) / double(c.traced) : 0.0;
        out.samplesPerTracedRay = c.traced ? double(c.samples) / double(c.traced) : 0.0;
    }
    void renderStraight(const StraightSetup& s, const Camera& cam, const Params& p, Image& out) override {
        const int npix = cam.width * cam.height;
        m_rgba.allocate(std::size_t(npix));
        m_depth.allocate(std::size_t(npix));
        const TextureVolume vol{s.sampleGrid ? m_gridTex.tex : m_volume.tex};
        if (!vol.tex) throw Error("tetray: nothing to sample (no volume or no resampled grid)");
        const TransferView tf = transferView(cam);
        const dim3 block(16, 8), grid((cam.width + 15) / 16, (cam.height + 7) / 8);
        TREPHINE_CUDA(cudaMemset(m_counters.ptr, 0, sizeof(Counters)));
        TREPHINE_CUDA(cudaEventRecord(m_start));
        withStraightMap(s, [&](const auto& map) {
            straightKernel<<<grid, block>>>(map, vol, tf, p, cam, s.bmin, s.bmax, s.worldStep, m_rgba.ptr, m_depth.ptr, m_counters.ptr);
        });
        const Counters c = finishFrame(cam, out);
        out.samplesPerTracedRay = double(c.samples) / double(npix);
    }
    double resampleGrid(const GridGeometry& g) override {
        const std::size_t n = std::size_t(g.dims.x) * std::size_t(g.dims.y) * std::size_t(g.dims.z);
        m_grid.allocate(n);
        TREPHINE_CUDA(cudaEventRecord(m_start));
        TREPHINE_CUDA(cudaMemsetAsync(m_grid.ptr, 0, n * sizeof(float)));
        resampleKernel<<<(m_nt + 127) / 128, 128>>>(view(), TextureVolume{m_volume.tex}, g, m_grid.ptr);
        TREPHINE_CUDA(cudaGetLastError());
        m_gridTex.upload(m_grid.ptr, g.dims, true);
        TREPHINE_CUDA(cudaEventRecord(m_stop));
        TREPHINE_CUDA(cudaEventSynchronize(m_stop));
        float ms = 0;
        TREPHINE_CUDA(cudaEventElapsedTime(&ms, m_start, m_stop));
        return ms;
    }

  private:
    /// Waits for the frame's kernels, times them (events around the launches), downloads the
    /// image and returns the counters.
    Counters finishFrame(const Camera& cam, Image& out) {
        TREPHINE_CUDA(cudaGetLastError());
        TREPHINE_CUDA(cudaEventRecord(m_stop));
        TREPHINE_CUDA(cudaEventSynchronize(m_stop));
        float ms = 0;
        TREPHINE_CUDA(cudaEventElapsedTime(&ms, m_start, m_stop));
        download(cam, out);
        Counters c{};
        TREPHINE_CUDA(cudaMemcpy(&c, m_counters.ptr, sizeof(Counters), cudaMemcpyDeviceToHost));
        out.milliseconds = ms;
        return c;
    }
    void download(const Camera& cam, Image& out) {
        const std::size_t npix = std::size_t(cam.width) * std::size_t(cam.height);
        out.width = cam.width;
        out.height = cam.height;
        out.rgba.resize(npix);
        out.depth.resize(npix);
        TREPHINE_CUDA(cudaMemcpy(out.rgba.data(), m_rgba.ptr, npix * sizeof(glm::vec4), cudaMemcpyDeviceToHost));
        TREPHINE_CUDA(cudaMemcpy(out.depth.data(), m_depth.ptr, npix * sizeof(float), cudaMemcpyDeviceToHost));
    }
    DeviceBuffer<glm::vec3> m_rest, m_vol, m_positions;
    DeviceBuffer<glm::ivec4> m_tets, m_nb;
    DeviceBuffer<glm::mat3> m_volToBary, m_restA, m_tetA, m_vertA;
    DeviceBuffer<float> m_restVolume, m_opaque, m_depth, m_grid, m_tetStep;
    TetClassifier m_classifier;
    unsigned m_uploadedScales = ~0u;
    std::vector<glm::vec4> m_hostTable;
    DeviceBuffer<glm::ivec2> m_bfaces;
    DeviceBuffer<int> m_incOffset, m_incTets;
    DeviceBuffer<glm::vec4> m_table, m_rgba;
    DeviceBuffer<std::uint64_t> m_layers;
    DeviceBuffer<Counters> m_counters;
    Texture3D m_volume, m_gridTex;
    const glm::dvec3* m_disp = nullptr;
    double m_dispScale = 1000.0;
    std::optional<StyleView> m_styles; ///< with device pointers
    DeviceBuffer<glm::vec4> m_styleMaps, m_styleLut;
    DeviceBuffer<StyleView> m_styleView;
    bool m_usePositions = false;
    int m_nt = 0, m_nv = 0, m_nbf = 0, m_tfSize = 0;
    float m_lo = 0, m_hi = 1;
    cudaEvent_t m_start{}, m_stop{};
};

} // namespace

std::unique_ptr<Renderer> makeCudaRenderer() {
    int n = 0;
    if (cudaGetDeviceCount(&n) != cudaSuccess || n == 0) {
        cudaGetLastError();
        return nullptr;
    }
    return std::make_unique<CudaRenderer>();
}

std::string cudaRendererDevice() {
    int n = 0;
    if (cudaGetDeviceCount(&n) != cudaSuccess || n == 0) {
        cudaGetLastError();
        return {};
    }
    cudaDeviceProp prop{};
    cudaGetDeviceProperties(&prop, 0);
    return prop.name;
}

} // namespace trephine::tetray
