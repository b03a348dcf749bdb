// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Marching a ray through a volume to where something begins: the first bone along a view ray
/// (3D picking, aiming the burr), where a trajectory meets the skull, how thick the skull is
/// under a point. One implementation for every caller, and the Hounsfield thresholds named once.
#include <cmath>
#include <optional>

#include <glm/glm.hpp>

#include "simulation/image/image.h"

namespace trephine {

/// Hounsfield units the product uses (CT).
namespace hu {
inline constexpr double kAir = -1000.0;  ///< outside the scan
/// Bone: the drill's half occupancy, the skull's isosurface, where a trajectory meets the skull.
inline constexpr double kBone = 400.0;
/// 3D picking on bone: lower than kBone so a click on thin bone (partial-volume voxels of the
/// temporal squama) still lands on it.
inline constexpr double kBonePick = 250.0;
/// 3D picking on the skin (Shift+click).
inline constexpr double kSkin = -300.0;
} // namespace hu

struct MarchOptions {
    double tMin = 0.0, tMax = 0.0; ///< the ray's parameter range (mm along a unit direction)
    double step = 0.25;            ///< sample spacing (mm)
    /// Bisections of the last outside / first inside interval; 0: the first inside sample's t.
    int bisections = 0;
    /// A ray that starts inside reports nothing until it has been outside (a view ray that
    /// begins in the head is not a hit at its start).
    bool needOutsideFirst = false;
};

/// The first t in [tMin, tMax] at which `inside(origin + dir·t)` holds, sampled every `step`
/// (the last sample is tMax), refined by bisection; nullopt when it never does.
template <class Inside>
std::optional<double> firstCrossing(const glm::dvec3& origin, const glm::dvec3& dir, const MarchOptions& o, Inside&& inside) {
    if (!(o.step > 0.0) || !(o.tMax >= o.tMin)) return std::nullopt;
    const long n = long(std::ceil((o.tMax - o.tMin) / o.step - 1e-9));
    bool wasOutside = !o.needOutsideFirst;
    double prev = o.tMin;
    for (long i = 0; i <= n; ++i) {
        const double t = std::min(o.tMin + double(i) * o.step, o.tMax);
        if (inside(origin + dir * t)) {
            if (!wasOutside) continue;
            if (i == 0 || o.bisections <= 0) return t;
            double lo = prev, hi = t;
            for (int b = 0; b < o.bisections; ++b) {
                const double mid = 0.5 * (lo + hi);
                (inside(origin + dir * mid) ? hi : lo) = mid;
            }
            return hi;
        }
        wasOutside = true;
        prev = t;
    }
    return std::nullopt;
}

/// A run of samples inside along a ray: from its first inside sample to its last.
struct Span {
    double start = 0.0, end = 0.0;
    double length() const { return end - start; }
};

/// The first run inside along the ray that ends with `gapMm` of outside (so the skull's two
/// tables and the diploë between them count as one run), sampled every `step` from tMin;
/// nullopt when nothing inside begins within `giveUpMm` of tMin (or before tMax).
template <class Inside>
std::optional<Span> firstSpan(const glm::dvec3& origin, const glm::dvec3& dir, double tMin, double tMax, double step,
                              double gapMm, double giveUpMm, Inside&& inside) {
    if (!(step > 0.0)) return std::nullopt;
    const long gapSamples = std::max(1L, std::lround(gapMm / step));
    std::optional<Span> run;
    long outsideRun = 0;
    for (long i = 0;; ++i) {
        const double t = tMin + double(i) * step;
        if (t >= tMax) break;
        if (inside(origin + dir * t)) {
            if (!run) run = Span{t, t};
            run->end = t;
            outsideRun = 0;
        } else if (run) {
            if (++outsideRun >= gapSamples) break;
        } else if (t - tMin > giveUpMm) {
            break;
        }
    }
    return run;
}

/// The highest voxel at or above `boneHu` in the CT's middle column (the vertex, for a head),
/// in patient mm; the volume's centre when the column holds none.
glm::dvec3 topOfHead(const Image& ct, double boneHu = hu::kBone);

/// "Is this bone?" on a CT (trilinear, air outside the scan).
struct BoneAt {
    const Image& ct;
    double threshold = hu::kBone;
    bool operator()(const glm::dvec3& p) const { return ct.samplePatient(p, hu::kAir) >= threshold; }
};
/// "Is this inside the mask?" on a binary mask (trilinear ≥ ½, nothing outside the grid).
struct InsideMask {
    const Image& mask;
    bool operator()(const glm::dvec3& p) const { return mask.samplePatient(p, 0.0) >= 0.5; }
};

} // namespace trephine
