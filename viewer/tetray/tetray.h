// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The tetrahedral ray caster's host API (reference chapter 4): a deformable tetrahedral mesh
/// whose vertices carry coordinates into an undeformed volume, rendered by casting rays through
/// the deformed mesh. Two backends run the same kernel (tetray_kernels.h): CPU threads (used by
/// CI and machines without CUDA) and CUDA (the volume in a 3D texture, the mesh in flat device
/// arrays, deformed positions optionally read straight from the FEM's device buffer).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "simulation/common/error.h"
#include "simulation/mesh/tet_mesh.h"
#include "viewer/tetray/straight_kernels.h"

namespace trephine::tetray {

/// The static part of a mesh, prepared once: topology with neighbour faces, rest positions,
/// volume coordinates, per-tet volume→barycentric matrices, vertex→tet incidence.
struct PreparedMesh {
    std::vector<glm::vec3> rest, vol;
    std::vector<glm::ivec4> tets, nb;
    std::vector<glm::mat3> volToBary, restA;
    std::vector<float> restVolume;
    std::vector<glm::ivec2> bfaces;
    std::vector<int> incOffset, incTets;
};

/// Throws Error if the mesh lacks volume coordinates or topology.
PreparedMesh prepareMesh(const TetMesh& mesh);

/// A host view of a prepared mesh (positions: deformed world positions or null for the rest
/// ones; tetA: per-tet maps or null). The vectors must outlive the view.
MeshView hostView(const PreparedMesh& mesh, const std::vector<glm::vec3>* positions = nullptr,
                  const std::vector<glm::mat3>* tetA = nullptr);

/// A transfer function for the volume: colour and opacity per unit volume length at control
/// points over a scalar range, sampled into a table.
struct TransferFunction {
    struct Point {
        float value;
        glm::vec3 colour;
        float opacity; ///< per voxel of path
    };
    std::vector<Point> points; ///< ascending values
    std::vector<glm::vec4> table(int size = 256) const;
    float lo() const { return points.empty() ? 0.0f : points.front().value; }
    float hi() const { return points.empty() ? 1.0f : points.back().value; }
};

/// Per-tet sampling classes for empty-space skipping and adaptive steps (Params::emptySkip,
/// adaptiveMaxScale). A tet samples the volume only inside its rest volume-space box (its
/// samples live there whatever the deformation), so its value range is fixed: taken from 4³
/// min/max bricks covering the box plus the one-voxel footprint of trilinear sampling and the
/// gradient (conservative). The transfer function classifies the range: 0 when every value in
/// it is transparent, else a step multiplier in [1, adaptiveMaxScale] that is > 1 only where
/// opacity per voxel and opacity-weighted colour vary by less than adaptiveTolerance.
/// Both backends use it on the host: ranges once per mesh and volume, classes once per transfer
/// function and parameters (cached).
class TetClassifier {
  public:
    void setMesh(const PreparedMesh& mesh);
    void setVolume(const std::vector<float>& voxels, const glm::ivec3& dims);
    /// nullptr when `p` asks for neither option (or the mode cannot use them); else one value
    /// per tet. Throws Error when the mesh or volume is missing.
    const std::vector<float>* scales(const std::vector<glm::vec4>& table, float lo, float hi, const Params& p);
    /// Min and max volume value each tet can sample.
    const std::vector<glm::vec2>& ranges();
    /// Changes whenever scales() recomputes (for backends that upload them).
    unsigned version() const { return m_version; }

  private:
    /// What the classes were computed for.
    struct Key {
        int emptySkip = -1;
        float maxScale = -1, tolerance = -1, lo = 0, hi = 0;
        std::vector<glm::vec4> table;
        bool operator==(const Key& o) const { // (spelled out: the CUDA build is C++17)
            return emptySkip == o.emptySkip && maxScale == o.maxScale && tolerance == o.tolerance && lo == o.lo && hi == o.hi &&
                   table == o.table;
        }
    };
    unsigned m_version = 0;
    std::vector<glm::vec3> m_lo, m_hi; // per tet, rest volume-space box
    std::vector<float> m_bricks;       // scanMinMaxBricks: (min, max) per 4³ brick
    glm::ivec3 m_brickDims{0}, m_dims{0};
    std::vector<glm::vec2> m_ranges;
    bool m_rangesValid = false;
    std::vector<float> m_scales;
    Key m_key;
};

/// The T1 MRI transfer function used for the brain (values of an 8-bit T1 such as Colin27).
TransferFunction mrBrainTransfer();

/// What a frame produced.
struct Image {
    int width = 0, height = 0;
    std::vector<glm::vec4> rgba; ///< premultiplied, row 0 on top
    std::vector<float> depth;    ///< world ray t (mm) of the surface / first visible sample; ≥ 1e38 if none
    // statistics
    double milliseconds = 0.0;   ///< the frame (entry layers + rays), backend's own clock
    long long pixelsTraced = 0;  ///< pixels with an entry in front of the opaque depth
    long long pixelsSkipped = 0; ///< pixels whose opaque depth hides the mesh
    double tetsPerTracedRay = 0.0, samplesPerTracedRay = 0.0;
};

/// Where a frame runs.
class Renderer {
  public:
    virtual ~Renderer() = default;
    virtual const char* name() const = 0;
    virtual void setMesh(const PreparedMesh& mesh) = 0;
    /// Volume in x-fastest order, dims (nx, ny, nz), any float values.
    virtual void setVolume(const std::vector<float>& voxels, const glm::ivec3& dims) = 0;
    virtual void setTransferFunction(const TransferFunction& tf) = 0;
    /// Lit-sphere styles instead of the transfer function's colours (nullopt: off). The maps and
    /// table must outlive the renderer's use; the eye basis is filled from each frame's camera.
    /// CPU backend only for now (the CUDA one throws).
    virtual void setStyles(const std::optional<StyleView>& styles) = 0;
    /// Deformed world positions (one per vertex).
    virtual void setPositions(const std::vector<glm::vec3>& world) = 0;
    /// Rest positions plus a displacement buffer owned by someone else (the FEM): a host pointer
    /// for the CPU backend, a device pointer for the CUDA one. Scale converts to world units.
    virtual void setDisplacementBuffer(const glm::dvec3* u, double scale) = 0;
    /// Renders. `opaqueDepth` (optional, width×height world t): rays start only where the mesh
    /// is in front of it and stop there.
    virtual void render(const Camera& camera, const Params& params, Image& out,
                        const std::vector<float>* opaqueDepth = nullptr) = 0;

    /// Straight-ray casting for oracles and the study: through `setup`'s map over the volume,
    /// or, with `sampleGrid`, over the grid made by the last resampleGrid().
    struct StraightSetup {
        int kind = 0; ///< 0: affine map, 1: analytic push, 2: twist and stretch
        AffineMap affine;
        PushMap push;
        TwistMap twist;
        glm::vec3 bmin{0.0f}, bmax{0.0f}; ///< world box the rays march through
        float worldStep = 0.5f;
        bool sampleGrid = false;
    };
    virtual void renderStraight(const StraightSetup& setup, const Camera& camera, const Params& params, Image& out) = 0;
    /// The alternative the reference avoids: rasterises the current deformed mesh into a world
    /// grid (volume values at each covered voxel centre, 0 elsewhere). Returns milliseconds.
    virtual double resampleGrid(const GridGeometry& grid) = 0;
};

/// Calls f with the setup's map by its kind (affine, push or twist): one dispatch for both backends.
template <class F>
decltype(auto) withStraightMap(const Renderer::StraightSetup& s, F&& f) {
    switch (s.kind) {
    case 1: return f(s.push);
    case 2: return f(s.twist);
    default: return f(s.affine);
    }
}

std::unique_ptr<Renderer> makeCpuRenderer();
/// nullptr when this build has no CUDA or no GPU is present.
std::unique_ptr<Renderer> makeCudaRenderer();
std::string cudaRendererDevice();

/// A camera looking at `target` from `eye` with vertical field of view `fovYDeg`.
Camera lookAt(const glm::vec3& eye, const glm::vec3& target, const glm::vec3& up, float fovYDeg, int width, int height);

/// PSNR (dB) of the premultiplied RGB of two images composited over black (peak 1).
double psnr(const Image& a, const Image& b);
/// Writes an RGBA image composited over `background` as binary PPM (a test/debug aid; the
/// application writes PNG through VTK).
void writePpm(const Image& img, const std::string& path, const glm::vec3& background = glm::vec3(0.0f));

} // namespace trephine::tetray
