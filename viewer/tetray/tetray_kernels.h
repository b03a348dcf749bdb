// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The tetrahedral ray caster with an underlying volume (reference chapter 4): one kernel for the
/// CPU backend (which CI tests) and the CUDA backend (which the study measures).
///
/// Frames:
///  - *world*: the frame of the mesh positions and the camera (Trephine: LPS mm). Ray parameters
///    `t` are world distances from the eye along a unit direction.
///  - *volume*: continuous voxel-index space of the underlying volume (voxel centres at integers).
///    Each vertex carries its volume coordinate; rays are sampled there, so the volume is never
///    resampled when the mesh deforms (inverse ray deformation, reference section 4.3).
///  - Per tet, A = ∂volume/∂world = DV·DW⁻¹ (edge matrices in volume and world space): the inverse
///    of the deformation gradient in volume units. A volume-space gradient g maps to the world
///    normal Aᵀg (illumination correction, reference 4.4.3: F⁻ᵀg), or equivalently the light and
///    view directions map into volume space by A (F⁻¹).
///
/// Conventions of the mesh (trephine::TetMesh): positively oriented tets; face f is opposite
/// vertex f with outward winding; boundary faces are (tet, face) pairs.
///
/// Plücker test (reference Alg. 4.2/4.3), made watertight: vertex positions are taken relative to
/// the ray origin and each edge's side value d·(rᵢ×rⱼ) is computed in one canonical vertex order
/// (lower global index first) and negated for the other, so two tets (or two boundary faces)
/// sharing an edge see bit-identical values: a ray can neither slip between them nor be counted
/// by both as inside.
#include <cstdint>

#include "simulation/core/hd.h"

namespace trephine::tetray {

enum class Mode : int { Fvr = 0, Isosurface = 1 };
/// What happens at the end of a tet's segment when the step does not divide it (reference 4.4.1).
enum class Rounding : int {
    None = 0,  ///< restart at every entry, last sample's opacity corrected to its shorter step
    Ceil = 1,  ///< each tet's last sample lies at or past its exit (extrapolated on the ray); the
               ///< next segment's samples continue one step after it
    Floor = 2, ///< stop before the exit; the next segment's first sample completes the step
};
enum class Illumination : int {
    Off = 0,                ///< volume-space gradient used as if it were the world normal
    GradientCorrection = 1, ///< world normal = normalize(Aᵀ g) per sample
    LightTransform = 2,     ///< light and view mapped into volume space by A (faster; exact for
                            ///< rotations and uniform scaling, approximate under shear/stretch)
};

/// Pinhole camera in world space; pixel (x, y) has its centre at (x + 0.5, y + 0.5), row 0 on top.
struct Camera {
    glm::vec3 eye{0.0f}, forward{0, 0, -1}, right{1, 0, 0}, up{0, 1, 0}; ///< orthonormal
    float tanHalfFovY = 0.5f;
    int width = 0, height = 0;
};

/// Flat, read-only views of the mesh (device or host pointers).
struct MeshView {
    const glm::vec3* rest = nullptr;      ///< world positions (mm); the positions when disp is null
    const glm::dvec3* disp = nullptr;     ///< optional displacements, e.g. the FEM state (metres)
    double dispScale = 1000.0;            ///< disp units → world units (m → mm)
    const glm::vec3* positions = nullptr; ///< optional deformed world positions; wins over rest+disp
    const glm::vec3* vol = nullptr;       ///< volume coordinate per vertex
    const glm::ivec4* tets = nullptr;
    const glm::ivec4* nb = nullptr;       ///< per face: (neighbour tet << 2) | its face, or −1
    const glm::mat3* volToBary = nullptr; ///< per tet: inverse of [v1−v0, v2−v0, v3−v0] (volume)
    const glm::mat3* tetA = nullptr;      ///< per tet ∂vol/∂world (per frame)
    const glm::mat3* vertA = nullptr;     ///< per vertex, rest-volume-weighted mean of tetA (per frame)
    const glm::ivec2* bfaces = nullptr;   ///< boundary (tet, face)
    /// Optional per tet (FVR with the transfer function, straight segments): 0 = every value
    /// the tet can sample is transparent (crossed without sampling), else the step multiplier
    /// (≥ 1) its classified values allow (TetClassifier).
    const float* tetStep = nullptr;
    int boundaryCount = 0;
    int tetCount = 0;
    int vertexCount = 0;
};

/// Lit-sphere styles (stylefx, reference 3.3.3): `count` premultiplied RGBA sphere maps of
/// mapSize² (row 0 on top, eye space: x right, y up, z toward the viewer), and a table over
/// [lo, hi] of (style A, style B, weight of B, opacity per unit length). The renderer fills the
/// world → eye basis from its camera each frame.
struct StyleView {
    const glm::vec4* maps = nullptr;
    int mapSize = 0, count = 0;
    const glm::vec4* lut = nullptr;
    int lutSize = 0;
    float lo = 0.0f, hi = 1.0f;
    /// Boundary emphasis (Levoy): opacity × smoothstep(gradLo, gradHi, |∇value|) per voxel, so
    /// a style shows at material boundaries, where the gradient is a normal, and not inside a
    /// uniform material, where it is noise; gradHi ≤ gradLo: off.
    float gradLo = 0.0f, gradHi = 0.0f;
    glm::vec3 eyeRight{1, 0, 0}, eyeUp{0, 1, 0}, eyeBack{0, 0, 1};
};

/// Colour (rgb) and opacity per unit of volume-space length (a) over a scalar range; with
/// `styles`, colour and opacity come from the style transfer function instead.
struct TransferView {
    const glm::vec4* table = nullptr;
    int size = 0;
    float lo = 0.0f, hi = 1.0f;
    const StyleView* styles = nullptr;
};

/// Bilinear lookup of sphere map `k` with an eye-space unit normal (the side facing the viewer).
TREPHINE_HD glm::vec4 lookupSphere(const StyleView& s, int k, glm::vec3 n) {
    if (n.z < 0.0f) n = -n;
    const int N = s.mapSize;
    const float r = glm::sqrt(n.x * n.x + n.y * n.y), lim = 1.0f - 1.0f / float(N);
    const float q = r > lim ? lim / r : 1.0f;
    const float fx = 0.5f * (n.x * q + 1.0f) * float(N) - 0.5f, fy = 0.5f * (1.0f - n.y * q) * float(N) - 0.5f;
    const int x0 = glm::clamp(int(glm::floor(fx)), 0, N - 1), y0 = glm::clamp(int(glm::floor(fy)), 0, N - 1);
    const int x1 = glm::min(x0 + 1, N - 1), y1 = glm::min(y0 + 1, N - 1);
    const float ax = glm::clamp(fx - float(x0), 0.0f, 1.0f), ay = glm::clamp(fy - float(y0), 0.0f, 1.0f);
    const glm::vec4* m = s.maps + std::size_t(k) * std::size_t(N) * std::size_t(N);
    auto at = [&](int x, int y) { return m[std::size_t(y) * std::size_t(N) + std::size_t(x)]; };
    return (at(x0, y0) * (1.0f - ax) + at(x1, y0) * ax) * (1.0f - ay) + (at(x0, y1) * (1.0f - ax) + at(x1, y1) * ax) * ay;
}

/// The style table's entry at a scalar value (nearest: style indices do not interpolate).
TREPHINE_HD glm::vec4 styleEntry(const StyleView& s, float value) {
    float x = (value - s.lo) / (s.hi - s.lo) * float(s.lutSize - 1);
    x = glm::clamp(x, 0.0f, float(s.lutSize - 1));
    return s.lut[int(x + 0.5f)];
}

/// The styled colour (premultiplied RGBA) of table entry `e` where the volume-space gradient is
/// `g` (A: volume per world, d: the ray's world direction): the outward normal of a dense
/// material is −gradient, looked up in eye space; styles A and B blended by the entry's weight.
TREPHINE_HD glm::vec4 styleShade(const StyleView& s, const glm::vec4& e, const glm::vec3& g, const glm::mat3& A, const glm::vec3& d) {
    const glm::vec3 nw = glm::transpose(A) * g; // world gradient
    const float gl = glm::length(nw);
    const glm::vec3 n = gl > 1e-6f ? -nw / gl : -d;
    const glm::vec3 ne(glm::dot(n, s.eyeRight), glm::dot(n, s.eyeUp), glm::dot(n, s.eyeBack));
    glm::vec4 m = lookupSphere(s, int(e.x), ne);
    if (e.y >= 0.0f && e.z > 0.0f) m = m * (1.0f - e.z) + lookupSphere(s, int(e.y), ne) * e.z;
    return m;
}

/// Everything that selects the speed/accuracy trade of one frame.
struct Params {
    Mode mode = Mode::Fvr;
    /// Floor: every sample inside the tet whose map it uses (exact on deformed meshes); ceil's
    /// straddling samples are extrapolated (TetRayDeformed: up to 0.27 step off the ray), and
    /// it is no faster since it carries its overshoot the same way.
    Rounding rounding = Rounding::Floor;
    Illumination illumination = Illumination::GradientCorrection;
    int smoothRay = 0;          ///< G¹ Hermite segments (reference 4.4.2)
    int smoothGradient = 0;     ///< per-vertex A interpolated (Eq. 4.18/4.19) instead of per-tet
    int orientationCheck = 0;   ///< Alg. 4.3: multiply the Plücker values by the tet's orientation
    int arbitraryOrientation = 0; ///< entry layers are the odd layers of all boundary faces
    int newtonIterations = 2;   ///< smooth rays: refinement of Δt (0 = the linear estimate)
    float step = 0.5f;          ///< sample distance, volume units (voxels)
    float isovalue = 0.5f;
    int refineIterations = 4;   ///< Eq. 3.6–3.7
    glm::vec3 isoColour{0.9f, 0.8f, 0.7f};
    float jitter = 0.0f;        ///< ray-start offset, fraction of a step (0 = off)
    /// Displacement tint (training, #21): > 0 blends each sample's colour toward tintColour by
    /// its displacement from the rest mesh, fully (80 %) at this many world units (mm) and more;
    /// 0: off. The displacement is exact per tet (affine), interpolated along the ray.
    float tintMm = 0.0f;
    glm::vec3 tintColour{1.0f, 0.15f, 0.05f};
    unsigned frame = 0;         ///< jitter seed
    float epsilon = 0.0f;       ///< Alg. 4.2 ε, relative to the tet's largest side value
    int layers = 5;             ///< K entry layers
    int maxTetsPerRay = 1 << 20;
    float ambient = 0.25f, diffuse = 0.7f, specular = 0.3f, shininess = 24.0f;
    int headlight = 1;          ///< light from the eye; else `lightDir`
    glm::vec3 lightDir{0, 0, 1}; ///< world, toward the light
    float earlyTermination = 0.99f;
    int shade = 1;
    /// Round 2, FVR with a transfer function on straight segments (the renderer ignores them
    /// otherwise): cross tets whose value range is wholly transparent without sampling, and
    /// lengthen the step up to `adaptiveMaxScale`× in tets whose classified colour and opacity
    /// vary by less than `adaptiveTolerance` over their range (1 = off).
    int emptySkip = 0;
    float adaptiveMaxScale = 1.0f;
    float adaptiveTolerance = 0.02f;
};

struct PixelResult {
    glm::vec4 rgba{0.0f}; ///< premultiplied
    float depth = 3.0e38f; ///< world t of the isosurface / first visible sample; huge if none
    int tets = 0, samples = 0;
    float length = 0.0f; ///< volume-space length of the traversed polyline (oracles)
};

inline constexpr std::uint64_t kEmptyLayer = ~std::uint64_t(0);

// ------------------------------------------------------------------------------------------------
// Small helpers

TREPHINE_HD glm::ivec3 faceLocal(int f) {
    switch (f) {
    case 0: return {1, 2, 3};
    case 1: return {0, 3, 2};
    case 2: return {0, 1, 3};
    default: return {0, 2, 1};
    }
}

TREPHINE_HD glm::vec3 pixelRay(const Camera& c, float px, float py) {
    const float aspect = float(c.width) / float(c.height);
    const float u = (2.0f * px / float(c.width) - 1.0f) * c.tanHalfFovY * aspect;
    const float v = (1.0f - 2.0f * py / float(c.height)) * c.tanHalfFovY;
    return glm::normalize(c.forward + u * c.right + v * c.up);
}

TREPHINE_HD glm::vec3 vertexWorld(const MeshView& m, int v) {
    if (m.positions) return m.positions[v];
    glm::vec3 p = m.rest[v];
    if (m.disp) p += glm::vec3(m.disp[v] * m.dispScale);
    return p;
}

TREPHINE_HD std::uint32_t hash32(std::uint32_t x) {
    x ^= x >> 16; x *= 0x7feb352dU; x ^= x >> 15; x *= 0x846ca68bU; x ^= x >> 16;
    return x;
}

/// Unsigned 64-bit atomic minimum on host (GCC builtins) or device; returns the old value.
TREPHINE_HD std::uint64_t atomicMinU64(std::uint64_t* p, std::uint64_t v) {
#if defined(__CUDA_ARCH__)
    return atomicMin(reinterpret_cast<unsigned long long*>(p), static_cast<unsigned long long>(v));
#else
    std::uint64_t old = __atomic_load_n(p, __ATOMIC_RELAXED);
    while (v < old && !__atomic_compare_exchange_n(p, &old, v, true, __ATOMIC_RELAXED, __ATOMIC_RELAXED)) {
    }
    return old;
#endif
}

TREPHINE_HD std::uint32_t floatToOrderedBits(float f) { // f >= 0
    union { float f; std::uint32_t u; } x{f};
    return x.u;
}
TREPHINE_HD float orderedBitsToFloat(std::uint32_t u) {
    union { std::uint32_t u; float f; } x{u};
    return x.f;
}

/// Canonical side value of the directed edge i→j for a ray with unit direction d, with r the
/// vertex positions relative to the ray origin and g their global indices.
/// Near zero, where float rounding could give inconsistent signs around a shared vertex (a ray
/// through a vertex would then be claimed by no face of its fan), the value is recomputed in
/// double from the same float inputs: products of floats are exact in double, so the sign is
/// the exact orientation except in a ~1e-16 band. The choice depends only on the edge, so
/// every face and tet sharing the edge still sees the same value.
TREPHINE_HD float canonicalSide(const glm::vec3& d, const glm::vec3& a, const glm::vec3& b) {
    const float s = glm::dot(d, glm::cross(a, b));
    const float bound = 1e-5f * (glm::abs(a.x) + glm::abs(a.y) + glm::abs(a.z)) * (glm::abs(b.x) + glm::abs(b.y) + glm::abs(b.z));
    if (glm::abs(s) > bound) return s;
    const glm::dvec3 da(a), db(b), dd(d);
    return float(glm::dot(dd, glm::cross(da, db)));
}
TREPHINE_HD float sideValue(const glm::vec3& d, const glm::vec3& ri, const glm::vec3& rj, int gi, int gj) {
    if (gi < gj) return canonicalSide(d, ri, rj);
    return -canonicalSide(d, rj, ri);
}

/// Plücker values of face (a, b, c) in outward winding, as weights of its vertices: all ≥ 0
/// when the ray enters through it, all ≤ 0 when it leaves (reference Eq. 4.2–4.3, Alg. 4.1). The
/// weight of a vertex is the side value of the opposite edge, so they are unnormalised
/// barycentric coordinates of the hit point.
struct FaceWeights {
    float wa, wb, wc;
};
TREPHINE_HD FaceWeights faceWeights(const glm::vec3& d, const glm::vec3& ra, const glm::vec3& rb, const glm::vec3& rc,
                                    int ga, int gb, int gc) {
    return {-sideValue(d, rb, rc, gb, gc), -sideValue(d, rc, ra, gc, ga), -sideValue(d, ra, rb, ga, gb)};
}

/// Barycentric coordinates of the ray's crossing of the plane of face (a, b, c), in double from
/// positions relative to the origin. The face *choice* is made from the float side values (which
/// are consistent between neighbours); the crossing point is then computed accurately: in float
/// the weights of a face seen nearly edge-on lose their digits to cancellation (absolute error
/// ~1e-7·|r|², which for an eye 100 mm away moves the point by ~1e-3 mm).
TREPHINE_HD glm::vec3 preciseWeights(const glm::vec3& d, const glm::vec3& o, const glm::vec3& a, const glm::vec3& b,
                                     const glm::vec3& c) {
    const glm::dvec3 dd(d), ra = glm::dvec3(a) - glm::dvec3(o), rb = glm::dvec3(b) - glm::dvec3(o), rc = glm::dvec3(c) - glm::dvec3(o);
    double wa = -glm::dot(dd, glm::cross(rb, rc)), wb = -glm::dot(dd, glm::cross(rc, ra)), wc = -glm::dot(dd, glm::cross(ra, rb));
    // Same sign for all three (entry: +, exit: −); a component of the other sign means the ray
    // passes just outside the triangle (a choice made at an edge or vertex, within rounding).
    // Clamping keeps the point on the triangle: on a face seen at a grazing angle the plane
    // crossing itself can lie far along the ray.
    const double sgn = (wa + wb + wc) < 0.0 ? -1.0 : 1.0;
    wa = glm::max(wa * sgn, 0.0);
    wb = glm::max(wb * sgn, 0.0);
    wc = glm::max(wc * sgn, 0.0);
    const double s = wa + wb + wc;
    if (!(s > 1e-300)) return glm::vec3(1.0f / 3.0f);
    return glm::vec3(float(wa / s), float(wb / s), float(wc / s));
}

/// Barycentric coordinates from a face's weights, clamped onto the triangle (see preciseWeights).
TREPHINE_HD glm::vec3 clampedWeights(const FaceWeights& w) {
    const float sgn = (w.wa + w.wb + w.wc) < 0.0f ? -1.0f : 1.0f;
    const glm::vec3 c = glm::max(glm::vec3(w.wa, w.wb, w.wc) * sgn, glm::vec3(0.0f));
    const float s = c.x + c.y + c.z;
    return s > 1e-30f ? c / s : glm::vec3(1.0f / 3.0f);
}

TREPHINE_HD glm::vec3 normalisedWeights(const FaceWeights& w) {
    const float s = w.wa + w.wb + w.wc;
    if (!(s > 1e-30f || s < -1e-30f)) return glm::vec3(1.0f / 3.0f);
    return glm::vec3(w.wa, w.wb, w.wc) / s;
}

// ------------------------------------------------------------------------------------------------
// Entry layers (reference: depth-peeled boundary faces, indices stored exactly)

/// Inserts boundary face `bf` into the per-pixel K-buffer `layers` (slot k of pixel p at
/// layers[k·npix + p], keys = (float bits of t) << 32 | face index, smallest first). With
/// `arbitrary`, faces are inserted regardless of orientation (2K slotCount; entries are the odd layers).
///
/// `lane` of `lanes` cooperating threads handles every lanes-th pixel of the face's bounding
/// box (the CUDA backend gives each face a block, so a few huge faces of a coarse mesh do not
/// serialise in a few threads); the CPU calls it with one lane.
TREPHINE_HD void rasterizeBoundaryFace(const MeshView& m, const Camera& cam, int bf, int slotCount, int arbitrary,
                                       std::uint64_t* layers, int lane = 0, int lanes = 1) {
    const glm::ivec2 tf = m.bfaces[bf];
    const glm::ivec4 tv = m.tets[tf.x];
    const glm::ivec3 fl = faceLocal(tf.y);
    const int g[3] = {tv[fl.x], tv[fl.y], tv[fl.z]};
    glm::vec3 r[3];
    float minX = 3e38f, minY = 3e38f, maxX = -3e38f, maxY = -3e38f;
    const float aspect = float(cam.width) / float(cam.height);
    for (int i = 0; i < 3; ++i) {
        r[i] = vertexWorld(m, g[i]) - cam.eye;
        const float z = glm::dot(r[i], cam.forward);
        if (!(z > 1e-6f)) return; // behind the eye: the camera must be outside the mesh
        const float x = glm::dot(r[i], cam.right) / (z * cam.tanHalfFovY * aspect);
        const float y = glm::dot(r[i], cam.up) / (z * cam.tanHalfFovY);
        const float px = (x + 1.0f) * 0.5f * float(cam.width);
        const float py = (1.0f - y) * 0.5f * float(cam.height);
        minX = glm::min(minX, px); maxX = glm::max(maxX, px);
        minY = glm::min(minY, py); maxY = glm::max(maxY, py);
    }
    const int x0 = glm::max(0, int(glm::floor(minX - 1.0f))), x1 = glm::min(cam.width - 1, int(glm::ceil(maxX + 1.0f)));
    const int y0 = glm::max(0, int(glm::floor(minY - 1.0f))), y1 = glm::min(cam.height - 1, int(glm::ceil(maxY + 1.0f)));
    const int npix = cam.width * cam.height;
    const int bw = x1 - x0 + 1, bh = y1 - y0 + 1;
    if (bw <= 0 || bh <= 0) return;
    for (int q = lane; q < bw * bh; q += lanes) {
            const int x = x0 + q % bw, y = y0 + q / bw;
            const glm::vec3 d = pixelRay(cam, float(x) + 0.5f, float(y) + 0.5f);
            const FaceWeights w = faceWeights(d, r[0], r[1], r[2], g[0], g[1], g[2]);
            const bool front = w.wa >= 0.0f && w.wb >= 0.0f && w.wc >= 0.0f;
            const bool back = w.wa <= 0.0f && w.wb <= 0.0f && w.wc <= 0.0f;
            if (!(front || (arbitrary && back))) continue;
            const glm::vec3 b = normalisedWeights(w);
            const glm::vec3 hit = b.x * r[0] + b.y * r[1] + b.z * r[2];
            const float t = glm::max(glm::dot(hit, d), 0.0f);
            std::uint64_t key = (std::uint64_t(floatToOrderedBits(t)) << 32) | std::uint64_t(std::uint32_t(bf));
            const int pix = y * cam.width + x;
            for (int k = 0; k < slotCount; ++k) {
                const std::uint64_t old = atomicMinU64(&layers[std::size_t(k) * npix + pix], key);
                if (old == kEmptyLayer) break;
                key = old > key ? old : key;
            }
        }
}

// ------------------------------------------------------------------------------------------------
// Per-frame affine maps

TREPHINE_HD glm::mat3 tetAffine(const MeshView& m, int t, const glm::mat3& fallback) {
    const glm::ivec4 v = m.tets[t];
    const glm::vec3 w0 = vertexWorld(m, v.x);
    const glm::mat3 DW(vertexWorld(m, v.y) - w0, vertexWorld(m, v.z) - w0, vertexWorld(m, v.w) - w0);
    const glm::vec3 u0 = m.vol[v.x];
    const glm::mat3 DV(m.vol[v.y] - u0, m.vol[v.z] - u0, m.vol[v.w] - u0);
    const float det = glm::determinant(DW);
    const float scale = glm::dot(DW[0], DW[0]) + glm::dot(DW[1], DW[1]) + glm::dot(DW[2], DW[2]);
    if (!(glm::abs(det) > 1e-9f * scale * glm::sqrt(scale))) return fallback; // collapsed tet
    return DV * glm::inverse(DW);
}

/// Rest-volume-weighted mean of the incident tets' A at vertex v (incidence in CSR form).
TREPHINE_HD glm::mat3 vertexAffine(const glm::mat3* tetA, const float* tetWeight, const int* incOffset,
                                   const int* incTets, int v) {
    glm::mat3 s(0.0f);
    float w = 0.0f;
    for (int k = incOffset[v]; k < incOffset[v + 1]; ++k) {
        const int t = incTets[k];
        s += tetWeight[t] * tetA[t];
        w += tetWeight[t];
    }
    return w > 0.0f ? s * (1.0f / w) : glm::mat3(1.0f);
}

// ------------------------------------------------------------------------------------------------
// Sampling helpers

TREPHINE_HD glm::vec4 lookupTransfer(const TransferView& tf, float v) {
    float x = (v - tf.lo) / (tf.hi - tf.lo) * float(tf.size - 1);
    x = glm::clamp(x, 0.0f, float(tf.size - 1));
    const int i = glm::min(int(x), tf.size - 2);
    const float f = x - float(i);
    return tf.table[i] * (1.0f - f) + tf.table[i + 1] * f;
}

template <class Sampler> TREPHINE_HD glm::vec3 volumeGradient(const Sampler& s, const glm::vec3& p) {
    const float h = 0.5f;
    return glm::vec3(s(p + glm::vec3(h, 0, 0)) - s(p - glm::vec3(h, 0, 0)), s(p + glm::vec3(0, h, 0)) - s(p - glm::vec3(0, h, 0)),
                     s(p + glm::vec3(0, 0, h)) - s(p - glm::vec3(0, 0, h))) /
           (2.0f * h);
}

/// Blinn–Phong, two-sided, with n, l, v unit vectors in one frame.
TREPHINE_HD glm::vec3 blinnPhong(const Params& p, const glm::vec3& base, glm::vec3 n, const glm::vec3& l, const glm::vec3& v) {
    if (glm::dot(n, v) < 0.0f) n = -n;
    const float nl = glm::max(glm::dot(n, l), 0.0f);
    const glm::vec3 h = glm::normalize(l + v);
    const float nh = glm::max(glm::dot(n, h), 0.0f);
    return base * (p.ambient + p.diffuse * nl) + glm::vec3(p.specular * glm::pow(nh, p.shininess));
}

/// Shading frame of a sample: A (volume per world) and, for LightTransform, the light and view
/// directions already mapped into volume space (unnormalised).
struct ShadeFrame {
    glm::mat3 A;
    glm::vec3 l, v;
};

template <class Sampler>
TREPHINE_HD glm::vec3 shadeSample(const Params& p, const Sampler& s, const glm::vec3& pos, const glm::vec3& base,
                                  const ShadeFrame& fr, const glm::vec3& Lw, const glm::vec3& Vw) {
    if (!p.shade) return base;
    const glm::vec3 g = volumeGradient(s, pos);
    const float gl = glm::length(g);
    if (!(gl > 1e-6f)) return base * (p.ambient + p.diffuse); // flat: no direction to shade with
    switch (p.illumination) {
    case Illumination::GradientCorrection: {
        const glm::vec3 n = glm::transpose(fr.A) * g;
        const float nl = glm::length(n);
        if (!(nl > 1e-12f)) return base * (p.ambient + p.diffuse);
        return blinnPhong(p, base, n / nl, Lw, Vw);
    }
    case Illumination::LightTransform: {
        const float ll = glm::length(fr.l), vl = glm::length(fr.v);
        if (!(ll > 1e-12f && vl > 1e-12f)) return base * (p.ambient + p.diffuse);
        return blinnPhong(p, base, g / gl, fr.l / ll, fr.v / vl);
    }
    default: return blinnPhong(p, base, g / gl, Lw, Vw);
    }
}

/// Cubic Hermite segment (reference Eq. 4.5–4.6).
struct Hermite {
    glm::vec3 p0, m0, p1, m1;
    TREPHINE_HD glm::vec3 at(float t) const {
        const float t2 = t * t, t3 = t2 * t;
        return (2 * t3 - 3 * t2 + 1) * p0 + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * p1 + (t3 - t2) * m1;
    }
    TREPHINE_HD glm::vec3 derivative(float t) const {
        const float t2 = t * t;
        return (6 * t2 - 6 * t) * p0 + (3 * t2 - 4 * t + 1) * m0 + (-6 * t2 + 6 * t) * p1 + (3 * t2 - 2 * t) * m1;
    }
};

/// Δt with |p(t+Δt) − p(t)| = d: the linear estimate Δt₀ = d/|p′(t)| refined by `iterations`
/// Newton steps on |p(t+Δt) − p(t)|² − d² (Eq. 4.15), falling back to Δt₀ when the result leaves
/// (0, 1] (Eq. 4.17).
TREPHINE_HD float hermiteStep(const Hermite& h, float t, float d, int iterations) {
    const float speed = glm::length(h.derivative(t));
    const float dt0 = speed > 1e-12f ? d / speed : 2.0f;
    if (iterations <= 0 || dt0 > 1.0f) return dt0;
    const glm::vec3 pt = h.at(t);
    float dt = dt0;
    for (int i = 0; i < iterations; ++i) {
        const glm::vec3 diff = h.at(t + dt) - pt;
        const float f = glm::dot(diff, diff) - d * d;
        const float df = 2.0f * glm::dot(diff, h.derivative(t + dt));
        if (!(glm::abs(df) > 1e-20f)) break;
        dt -= f / df;
    }
    return (dt > 0.0f && dt <= 1.0f) ? dt : dt0;
}

// ------------------------------------------------------------------------------------------------
// The per-ray integrator

/// A vertex of the ray's polyline in volume space: an entry or exit point.
struct RayNode {
    glm::vec3 v{0.0f};  ///< volume
    glm::vec3 w{0.0f};  ///< world
    float t = 0.0f;     ///< world ray parameter
    ShadeFrame frame{}; ///< per-vertex-interpolated frame at this point (smooth gradients)
};

struct Integrator {
    glm::vec3 colour{0.0f};
    float alpha = 0.0f;
    float depth = 3.0e38f;
    bool done = false;
    int samples = 0;
    float carry = 0.0f;       ///< floor, ceil, smooth: distance along the segment to the next sample
    float startOffset = 0.0f; ///< the ray's jitter offset in [0, step) (0 without jitter)
    bool haveCur = false;     ///< ceil: this entry layer has started sampling
    bool havePrev = false;  ///< isosurface: previous sample
    float prevVal = 0.0f, prevT = 0.0f;
    glm::vec3 prevV{0.0f}, prevW{0.0f};
};

template <class Sampler> struct RayContext {
    const MeshView& m;
    const Sampler& vol;
    const TransferView& tf;
    const Params& p;
    glm::vec3 o, d, Lw, Vw;
    float maxDepth;
};

/// One sample at volume position v (world w, ray t) weighing `len` volume units.
template <class Sampler>
TREPHINE_HD void takeSample(const RayContext<Sampler>& c, Integrator& it, const glm::vec3& v, const glm::vec3& w, float t,
                            float len, const ShadeFrame& fr, float uMm = -1.0f) {
    if (t > c.maxDepth) { it.done = true; return; }
    // The displacement tint's weight at this sample (0: none).
    const float tint = uMm >= 0.0f && c.p.tintMm > 0.0f ? 0.8f * glm::clamp(uMm / c.p.tintMm, 0.0f, 1.0f) : 0.0f;
    const float val = c.vol(v);
    ++it.samples;
    if (c.p.mode == Mode::Isosurface) {
        const bool inside = val >= c.p.isovalue;
        if (inside) {
            glm::vec3 hv = v, hw = w;
            float ht = t;
            if (it.havePrev) { // Eq. 3.6–3.7 between the previous and this sample
                glm::vec3 xp = it.prevV, xn = v;
                float vp = it.prevVal, vn = val, fp = 0.0f, fn = 1.0f;
                for (int i = 0; i < c.p.refineIterations; ++i) {
                    const float den = vn - vp;
                    if (!(glm::abs(den) > 1e-12f)) break;
                    const float f = fp + (fn - fp) * (c.p.isovalue - vp) / den;
                    const glm::vec3 xnew = xp + (xn - xp) * ((c.p.isovalue - vp) / den);
                    const float vnew = c.vol(xnew);
                    if (vnew >= c.p.isovalue) { xn = xnew; vn = vnew; fn = f; }
                    else { xp = xnew; vp = vnew; fp = f; }
                }
                const float den = vn - vp;
                const float s = glm::abs(den) > 1e-12f ? glm::clamp((c.p.isovalue - vp) / den, 0.0f, 1.0f) : 1.0f;
                const float f = fp + (fn - fp) * s;
                hv = xp + (xn - xp) * s;
                hw = it.prevW + (w - it.prevW) * f;
                ht = it.prevT + (t - it.prevT) * f;
            }
            if (ht > c.maxDepth) { it.done = true; return; }
            const glm::vec4 e = c.tf.styles ? styleEntry(*c.tf.styles, c.p.isovalue) : glm::vec4(-1.0f);
            if (e.x >= 0.0f) { // the style the style transfer function gives the isovalue
                const glm::vec4 m = styleShade(*c.tf.styles, e, volumeGradient(c.vol, hv), fr.A, c.d);
                it.colour = glm::mix(glm::vec3(m), c.p.tintColour * m.w, tint);
                it.alpha = m.w;
            } else {
                it.colour = glm::mix(shadeSample(c.p, c.vol, hv, c.p.isoColour, fr, c.Lw, c.Vw), c.p.tintColour, tint);
                it.alpha = 1.0f;
            }
            it.depth = ht;
            it.done = true;
            return;
        }
        it.havePrev = true;
        it.prevVal = val; it.prevV = v; it.prevW = w; it.prevT = t;
        return;
    }
    if (c.tf.styles) { // style transfer function: the sphere maps carry the lighting
        const StyleView& sv = *c.tf.styles;
        const glm::vec4 e = styleEntry(sv, val);
        if (!(e.w > 0.0f) || e.x < 0.0f || !(len > 0.0f)) return;
        float a = 1.0f - glm::pow(glm::max(1.0f - e.w, 0.0f), len);
        if (a < 1e-5f) return;
        const glm::vec3 g = volumeGradient(c.vol, v);
        if (sv.gradHi > sv.gradLo) a *= glm::smoothstep(sv.gradLo, sv.gradHi, glm::length(g));
        if (a < 1e-5f) return;
        const glm::vec4 m = styleShade(sv, e, g, fr.A, c.d);
        const float as = a * m.w; // the map's alpha: central transparency, contours
        if (it.alpha < 0.01f && it.alpha + (1.0f - it.alpha) * as >= 0.01f) it.depth = t;
        // m is premultiplied by its alpha (and so is the tint blended into it).
        it.colour += (1.0f - it.alpha) * a * glm::mix(glm::vec3(m), c.p.tintColour * m.w, tint);
        it.alpha += (1.0f - it.alpha) * as;
        if (it.alpha >= c.p.earlyTermination) it.done = true;
        return;
    }
    const glm::vec4 tfv = lookupTransfer(c.tf, val);
    if (!(tfv.w > 0.0f) || !(len > 0.0f)) return;
    const float a = 1.0f - glm::pow(glm::max(1.0f - tfv.w, 0.0f), len);
    if (a < 1e-5f) return;
    const glm::vec3 col = glm::mix(shadeSample(c.p, c.vol, v, glm::vec3(tfv), fr, c.Lw, c.Vw), c.p.tintColour, tint);
    if (it.alpha < 0.01f && it.alpha + (1.0f - it.alpha) * a >= 0.01f) it.depth = t;
    it.colour += (1.0f - it.alpha) * a * col;
    it.alpha += (1.0f - it.alpha) * a;
    if (it.alpha >= c.p.earlyTermination) it.done = true;
}

TREPHINE_HD ShadeFrame lerpFrame(const ShadeFrame& a, const ShadeFrame& b, float f) {
    return {a.A * (1.0f - f) + b.A * f, a.l * (1.0f - f) + b.l * f, a.v * (1.0f - f) + b.v * f};
}

TREPHINE_HD ShadeFrame frameFromA(const glm::mat3& A, const glm::vec3& Lw, const glm::vec3& Vw) {
    return {A, A * Lw, A * Vw};
}

/// The displacement (world units) at volume position v in tet `tet` (vertices tv, deformed world
/// positions tw): each vertex's deformed minus rest position, weighted by v's barycentric
/// coordinates (the deformation is affine in a tet).
TREPHINE_HD glm::vec3 displacementAt(const MeshView& m, int tet, const glm::ivec4& tv, const glm::vec3 (&tw)[4], const glm::vec3& v) {
    const glm::vec3 q = m.volToBary[tet] * (v - m.vol[tv.x]);
    return (1.0f - q.x - q.y - q.z) * (tw[0] - m.rest[tv.x]) + q.x * (tw[1] - m.rest[tv.y]) + q.y * (tw[2] - m.rest[tv.z]) +
           q.z * (tw[3] - m.rest[tv.w]);
}

/// Samples the straight segment n0→n1 of tet `tet` (C⁰ rays).
template <class Sampler>
TREPHINE_HD void integrateLinear(const RayContext<Sampler>& c, Integrator& it, const RayNode& n0, const RayNode& n1,
                                 const ShadeFrame& tetFrame, float step, const glm::vec3* u01 = nullptr) {
    const glm::vec3 dv = n1.v - n0.v;
    const float len = glm::length(dv);
    auto frameAt = [&](float f) { return c.p.smoothGradient ? lerpFrame(n0.frame, n1.frame, f) : tetFrame; };
    // The displacement tint: the displacement is affine in the tet, so linear along the segment.
    auto uAt = [&](float f) { return u01 ? glm::length(u01[0] + (u01[1] - u01[0]) * f) : -1.0f; };
    if (c.p.rounding == Rounding::Floor) {
        float s = it.carry;
        while (s <= len && !it.done) {
            const float f = len > 0.0f ? s / len : 0.0f;
            takeSample(c, it, n0.v + dv * f, n0.w + (n1.w - n0.w) * f, n0.t + (n1.t - n0.t) * f, step, frameAt(f), uAt(f));
            s += step;
        }
        it.carry = s - len;
    } else if (c.p.rounding == Rounding::Ceil) {
        // Samples at distances carry, carry + step, … along this segment until one lies at or
        // past its exit; that last one is extrapolated by this tet's map at the same fraction of
        // the segment, so it stays on the ray (world and volume position from one parameter),
        // and the next segment continues one step after it: the overshoot is carried as a
        // distance along the new segment, never re-aimed from the old sample's position (which
        // lies off the new segment once the mesh bends). A layer starts at its entry (plus the
        // jitter offset). A segment that the previous sample already covered takes none.
        if (!it.haveCur) {
            it.carry = it.startOffset;
            it.haveCur = true;
        } else if (it.carry - step >= len) {
            it.carry -= len;
            return;
        }
        float s = it.carry;
        for (;;) {
            if (it.done) return;
            const float f = len > 0.0f ? s / len : 1.0f;
            takeSample(c, it, n0.v + dv * f, n0.w + (n1.w - n0.w) * f, n0.t + (n1.t - n0.t) * f, step,
                       frameAt(glm::clamp(f, 0.0f, 1.0f)), uAt(f));
            if (s >= len) break;
            s += step;
        }
        it.carry = s + step - len;
    } else { // None: restart at each entry; the last sample weighs what is left of the segment
        // The segment is cut into intervals of one step (the last one shorter); each interval's
        // sample lies at the same jittered fraction of it (stratified), so jitter moves every
        // sample and the weights stay exact.
        const int n = glm::max(1, int(glm::ceil(len / step - 1e-4f)));
        const float u = step > 0.0f ? it.startOffset / step : 0.0f;
        for (int k = 0; k < n && !it.done; ++k) {
            const float s0 = step * float(k), w = glm::min(step, len - s0);
            const float f = len > 0.0f ? (s0 + u * w) / len : 0.0f;
            takeSample(c, it, n0.v + dv * f, n0.w + (n1.w - n0.w) * f, n0.t + (n1.t - n0.t) * f, w, frameAt(f), uAt(f));
        }
    }
}

/// A segment crossed without sampling (its tet is transparent): the next sampled segment starts
/// afresh at its entry plus the ray's jitter offset, as a new entry layer does.
TREPHINE_HD void skipLinear(Integrator& it) {
    it.carry = it.startOffset;
    it.haveCur = false;
}

/// Samples the Hermite segment n0→n1 of tet `tet` with tangents m0, m1 (G¹ rays): the step is
/// kept in volume space (Eq. 4.8), world positions and per-sample frames come from the sample's
/// barycentric coordinates in the tet (Eq. 4.19).
template <class Sampler>
TREPHINE_HD void integrateSmooth(const RayContext<Sampler>& c, Integrator& it, const RayNode& n0, const RayNode& n1,
                                 const glm::vec3& m0, const glm::vec3& m1, int tet, const glm::vec3 (&tw)[4],
                                 const ShadeFrame& tetFrame, const ShadeFrame (&vf)[4]) {
    const Hermite h{n0.v, m0, n1.v, m1};
    const glm::ivec4 tv = c.m.tets[tet];
    const glm::vec3 v0 = c.m.vol[tv.x];
    const glm::mat3 B = c.m.volToBary[tet];
    float t = 0.0f;
    float dist = it.carry;
    glm::vec3 prev = n0.v;
    for (int guard = 0; guard < 100000 && !it.done; ++guard) {
        float dt = dist > 0.0f ? hermiteStep(h, t, dist, c.p.newtonIterations) : 0.0f;
        if (t + dt > 1.0f) {
            const float left = glm::length(n1.v - prev);
            it.carry = glm::max(dist - left, 0.0f);
            if (it.carry <= 0.0f) it.carry = 1e-4f * c.p.step;
            return;
        }
        t += dt;
        const glm::vec3 v = h.at(t);
        prev = v;
        const glm::vec3 q3 = B * (v - v0);
        const glm::vec4 q(1.0f - q3.x - q3.y - q3.z, q3.x, q3.y, q3.z);
        const glm::vec3 w = q.x * tw[0] + q.y * tw[1] + q.z * tw[2] + q.w * tw[3];
        const float rt = glm::dot(w - c.o, c.d);
        ShadeFrame fr = tetFrame;
        if (c.p.smoothGradient) {
            fr.A = q.x * vf[0].A + q.y * vf[1].A + q.z * vf[2].A + q.w * vf[3].A;
            fr.l = q.x * vf[0].l + q.y * vf[1].l + q.z * vf[2].l + q.w * vf[3].l;
            fr.v = q.x * vf[0].v + q.y * vf[1].v + q.z * vf[2].v + q.w * vf[3].v;
        }
        float uMm = -1.0f;
        if (c.p.tintMm > 0.0f) // the displacement where the sample lies: barycentric in the tet
            uMm = glm::length(w - (q.x * c.m.rest[tv.x] + q.y * c.m.rest[tv.y] + q.z * c.m.rest[tv.z] + q.w * c.m.rest[tv.w]));
        takeSample(c, it, v, w, rt, c.p.step, fr, uMm);
        dist = c.p.step;
    }
}

/// Puts a node at parameter n.t exactly on the ray and maps it into volume space with the tet's
/// affine map (Eq. 4.4 in matrix form: the barycentric interpolation of the vertices' volume
/// coordinates is the affine map v0 + A·(w − w0)). Only t comes from the face's barycentric
/// point, so a face that (nearly) contains the ray, where the barycentric point is arbitrary
/// across the face, cannot move the sample off the ray; and consecutive t's telescope, so the
/// traversed length is exactly last exit − first entry.
TREPHINE_HD void placeOnRay(const MeshView& m, int tet, const glm::ivec4& tv, const glm::vec3 (&tw)[4], const glm::vec3& o,
                            const glm::vec3& d, RayNode& n) {
    n.w = o + d * n.t;
    n.v = m.vol[tv.x] + m.tetA[tet] * (n.w - tw[0]);
}

/// Renders one pixel: the K entry layers, the Plücker traversal through neighbours, and the
/// segments' sampling. `layers` as written by rasterizeBoundaryFace (2K slotCount when
/// arbitraryOrientation). `maxDepth`: world t of opaque geometry in front (huge if none).
///
/// SR, SG, MODE ≥ 0 fix smoothRay, smoothGradient and mode at compile time (the CUDA backend
/// launches one specialisation per combination: the dead paths then cost no registers); −1 reads
/// them from `params`.
template <class Sampler, int SR = -1, int SG = -1, int MODE = -1>
TREPHINE_HD PixelResult renderPixel(const MeshView& m, const Sampler& vol, const TransferView& tf, const Params& params,
                                    const Camera& cam, const std::uint64_t* layers, int x, int y, float maxDepth) {
    Params p = params;
    if (SR >= 0) p.smoothRay = SR;
    if (SG >= 0) p.smoothGradient = SG;
    if (MODE >= 0) p.mode = Mode(MODE);
    PixelResult out;
    const int npix = cam.width * cam.height;
    const int pix = y * cam.width + x;
    const glm::vec3 o = cam.eye;
    const glm::vec3 d = pixelRay(cam, float(x) + 0.5f, float(y) + 0.5f);
    const glm::vec3 Vw = -d;
    const glm::vec3 Lw = p.headlight ? -d : glm::normalize(p.lightDir);
    const RayContext<Sampler> c{m, vol, tf, p, o, d, Lw, Vw, maxDepth};
    Integrator it;
    const std::uint32_t jseed = hash32(std::uint32_t(pix) * 9781u + p.frame * 6271u + 1u);
    const float jitter = p.jitter * p.step * (float(jseed >> 8) * (1.0f / 16777216.0f));
    it.carry = jitter;
    it.startOffset = jitter;
    const bool smoothFrames = p.smoothGradient && m.vertA;
    const int slotCount = p.arbitraryOrientation ? 2 * p.layers : p.layers;
    const int stride = p.arbitraryOrientation ? 2 : 1;
    float lastExit = -3.0e38f;
    int tetsLeft = p.maxTetsPerRay;

    for (int k = 0; k < slotCount && !it.done; k += stride) {
        const std::uint64_t key = layers[std::size_t(k) * npix + pix];
        if (key == kEmptyLayer) break;
        const float tEntry = orderedBitsToFloat(std::uint32_t(key >> 32));
        if (tEntry >= maxDepth) break;
        if (tEntry < lastExit - 1e-5f * glm::abs(lastExit)) continue; // duplicate of a traversed entry
        const glm::ivec2 bf = m.bfaces[int(key & 0xffffffffu)];
        int tet = bf.x, entryFace = bf.y;

        // Entry point from the entry face's Plücker weights.
        glm::ivec4 tv = m.tets[tet];
        glm::vec3 tw[4] = {vertexWorld(m, tv.x), vertexWorld(m, tv.y), vertexWorld(m, tv.z), vertexWorld(m, tv.w)};
        glm::vec3 r[4] = {tw[0] - o, tw[1] - o, tw[2] - o, tw[3] - o};
        RayNode node;
        {
            const glm::ivec3 fl = faceLocal(entryFace);
            const glm::vec3 b = preciseWeights(d, o, tw[fl.x], tw[fl.y], tw[fl.z]);
            node.t = glm::dot(b.x * tw[fl.x] + b.y * tw[fl.y] + b.z * tw[fl.z] - o, d);
            placeOnRay(m, tet, tv, tw, o, d, node);
            if (smoothFrames)
                node.frame = frameFromA(b.x * m.vertA[tv[fl.x]] + b.y * m.vertA[tv[fl.y]] + b.z * m.vertA[tv[fl.z]], Lw, Vw);
        }
        it.haveCur = false;
        it.havePrev = false;
        // Smooth rays: the polyline is known one node ahead; the segment n0→n1 of `pendTet` is
        // drawn once n2 is known (tangent at n1 from n0 and n2).
        RayNode nPrev = node, n0 = node;
        bool havePrevNode = false, havePending = false;
        int pendTet = -1;
        glm::vec3 pendTw[4];
        ShadeFrame pendFrame{}, pendVf[4];
        RayNode n1;

        auto tetFrameOf = [&](int t) {
            const glm::mat3 A = m.tetA ? m.tetA[t] : glm::mat3(1.0f);
            return frameFromA(A, Lw, Vw);
        };
        auto drawSmooth = [&](const RayNode& a, const RayNode& b, const glm::vec3* before, const glm::vec3* after) {
            const float L = glm::length(b.v - a.v);
            glm::vec3 t0 = b.v - a.v, t1 = b.v - a.v;
            if (before) { const glm::vec3 s = b.v - *before; const float sl = glm::length(s); if (sl > 1e-12f) t0 = s * (L / sl); }
            if (after) { const glm::vec3 s = *after - a.v; const float sl = glm::length(s); if (sl > 1e-12f) t1 = s * (L / sl); }
            integrateSmooth(c, it, a, b, t0, t1, pendTet, pendTw, pendFrame, pendVf);
        };

        int stall = 0;
        for (;;) {
            if (--tetsLeft < 0) { it.done = true; break; }
            ++out.tets;
            float orient = 1.0f;
            if (p.orientationCheck) { // Alg. 4.3
                const float tp = glm::dot(tw[1] - tw[0], glm::cross(tw[2] - tw[0], tw[3] - tw[0]));
                orient = tp < 0.0f ? -1.0f : 1.0f;
            }
            // Exit face: the face (other than the entry) closest to meeting the exit condition
            // (Alg. 4.2), with ε relative to the tet's side values.
            // The six edges' side values, once per tet (each face uses three, with signs).
            const float e01 = orient * sideValue(d, r[0], r[1], tv.x, tv.y), e02 = orient * sideValue(d, r[0], r[2], tv.x, tv.z),
                        e03 = orient * sideValue(d, r[0], r[3], tv.x, tv.w), e12 = orient * sideValue(d, r[1], r[2], tv.y, tv.z),
                        e13 = orient * sideValue(d, r[1], r[3], tv.y, tv.w), e23 = orient * sideValue(d, r[2], r[3], tv.z, tv.w);
            // Face f = (a, b, c) outward: weights (−side(b,c), −side(c,a), −side(a,b)).
            const FaceWeights fw[4] = {{-e23, e13, -e12}, {e23, e02, -e03}, {-e13, e03, -e01}, {e12, e01, -e02}};
            const float maxAbs = glm::max(glm::max(glm::max(glm::abs(e01), glm::abs(e02)), glm::max(glm::abs(e03), glm::abs(e12))),
                                          glm::max(glm::abs(e13), glm::abs(e23)));
            const float eps = p.epsilon * maxAbs;
            float best = 3.0e38f;
            int exitFace = -1;
            FaceWeights bw{0, 0, 0};
#if defined(__CUDA_ARCH__)
#pragma unroll
#endif
            for (int f = 0; f < 4; ++f) {
                if (f == entryFace) continue;
                const FaceWeights& w = fw[f];
                const float sum = glm::max(w.wa, -eps) + glm::max(w.wb, -eps) + glm::max(w.wc, -eps);
                if (sum < best) { best = sum; exitFace = f; bw = w; }
            }
            const glm::ivec3 fl = faceLocal(exitFace);
            // Float weights lose digits to cancellation on a face seen at a grazing angle (small
            // weight sum next to large side values); only there recompute them in double.
            const glm::vec3 b = glm::abs(bw.wa + bw.wb + bw.wc) < 0.2f * maxAbs ? preciseWeights(d, o, tw[fl.x], tw[fl.y], tw[fl.z])
                                                                                 : clampedWeights(bw);
            RayNode exitNode;
            // A ray through an edge or vertex: the chosen face's crossing may fall (by rounding)
            // behind the entry; the ray then passes this tet at a point. Never step backwards.
            // An exit face (nearly) containing the ray: its crossing could be anywhere across the
            // face. The ray then runs along the face, and the neighbour, entered at once, takes
            // the segment.
            const bool alongFace = glm::abs(bw.wa + bw.wb + bw.wc) <= 1e-3f * maxAbs && m.nb[tet][exitFace] >= 0;
            exitNode.t = alongFace ? node.t : glm::max(glm::dot(b.x * tw[fl.x] + b.y * tw[fl.y] + b.z * tw[fl.z] - o, d), node.t);
            placeOnRay(m, tet, tv, tw, o, d, exitNode);
            if (smoothFrames)
                exitNode.frame = frameFromA(b.x * m.vertA[tv[fl.x]] + b.y * m.vertA[tv[fl.y]] + b.z * m.vertA[tv[fl.z]], Lw, Vw);

            out.length += glm::length(exitNode.v - node.v);
            if (!p.smoothRay) {
                const float scale = m.tetStep ? m.tetStep[tet] : 1.0f;
                if (scale > 0.0f && p.tintMm > 0.0f) {
                    const glm::vec3 u01[2] = {displacementAt(m, tet, tv, tw, node.v), displacementAt(m, tet, tv, tw, exitNode.v)};
                    integrateLinear(c, it, node, exitNode, tetFrameOf(tet), p.step * scale, u01);
                } else if (scale > 0.0f) {
                    integrateLinear(c, it, node, exitNode, tetFrameOf(tet), p.step * scale);
                } else {
                    skipLinear(it);
                }
            } else {
                if (havePending) { // draw the pending segment n0→n1 now that its successor is known
                    drawSmooth(n0, n1, havePrevNode ? &nPrev.v : nullptr, &exitNode.v);
                    nPrev = n0;
                    havePrevNode = true;
                }
                n0 = node;
                n1 = exitNode;
                pendTet = tet;
                for (int i = 0; i < 4; ++i) pendTw[i] = tw[i];
                pendFrame = tetFrameOf(tet);
                if (smoothFrames)
                    for (int i = 0; i < 4; ++i) pendVf[i] = frameFromA(m.vertA[tv[i]], Lw, Vw);
                havePending = true;
            }
            // Inverted tets can make a ray circle in place; give up on the layer after a run of
            // steps without progress (the rest of the ray still sees later layers).
            stall = exitNode.t > node.t ? 0 : stall + 1;
            if (it.done) break;
            if (stall > 64) { lastExit = exitNode.t; break; }
            const int nbv = m.nb[tet][exitFace];
            if (nbv < 0) { lastExit = exitNode.t; break; }
            tet = nbv >> 2;
            entryFace = nbv & 3;
            tv = m.tets[tet];
            for (int i = 0; i < 4; ++i) { tw[i] = vertexWorld(m, tv[i]); r[i] = tw[i] - o; }
            node = exitNode;
            if (node.t > maxDepth) { it.done = true; break; }
        }
        if (p.smoothRay && havePending && !it.done) drawSmooth(n0, n1, havePrevNode ? &nPrev.v : nullptr, nullptr);
    }
    out.rgba = glm::vec4(it.colour, it.alpha);
    out.depth = it.depth;
    out.samples = it.samples;
    return out;
}

} // namespace trephine::tetray
