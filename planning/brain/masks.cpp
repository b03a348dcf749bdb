// SPDX-License-Identifier: GPL-2.0-or-later
#include "planning/brain/masks.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <vector>

#include "simulation/image/distance_map.h"

namespace trephine::brain {

namespace {

const std::vector<std::uint8_t>& bits(const Image& m) {
    if (m.pixelType() != PixelType::UInt8) throw Error("mask: expected a uint8 mask");
    return std::get<std::vector<std::uint8_t>>(m.buffer());
}

Image like(const Image& m) { return Image(m.geometry(), PixelType::UInt8, Modality::Mask); }

/// Squared distance (mm²) from every voxel to the nearest voxel where `seed` is true (the core's
/// exact transform, simulation/image/distance_map.h).
std::vector<float> squaredDistance(const Image& m, bool seedValue) {
    const auto& b = bits(m);
    std::vector<std::uint8_t> seed(b.size());
    for (std::size_t i = 0; i < b.size(); ++i) seed[i] = (b[i] != 0) == seedValue;
    return squaredDistanceToSeedsMm2(m.geometry(), seed);
}

/// Flood fill over voxels equal to `value` from the given seeds (6-connected); marks `reached`.
void flood(const ImageGeometry& g, const std::vector<std::uint8_t>& b, std::uint8_t value, std::vector<std::size_t> stack,
           std::vector<std::uint8_t>& reached) {
    const int nx = g.dims.x, ny = g.dims.y, nz = g.dims.z;
    while (!stack.empty()) {
        const std::size_t i = stack.back();
        stack.pop_back();
        const int x = int(i % std::size_t(nx)), y = int((i / std::size_t(nx)) % std::size_t(ny)), z = int(i / (std::size_t(nx) * ny));
        const int nb[6][3] = {{x - 1, y, z}, {x + 1, y, z}, {x, y - 1, z}, {x, y + 1, z}, {x, y, z - 1}, {x, y, z + 1}};
        for (const auto& q : nb) {
            if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= nx || q[1] >= ny || q[2] >= nz) continue;
            const std::size_t j = g.linearIndex(q[0], q[1], q[2]);
            if (!reached[j] && b[j] == value) {
                reached[j] = 1;
                stack.push_back(j);
            }
        }
    }
}

} // namespace

Image threshold(const Image& image, double lo, double hi) {
    Image out = like(image);
    auto& o = std::get<std::vector<std::uint8_t>>(out.buffer());
    std::visit([&](const auto& v) {
        for (std::size_t i = 0; i < v.size(); ++i) o[i] = double(v[i]) >= lo && double(v[i]) <= hi;
    }, image.buffer());
    return out;
}

Image dilate(const Image& mask, double r) {
    const auto d = squaredDistance(mask, true);
    Image out = like(mask);
    auto& o = std::get<std::vector<std::uint8_t>>(out.buffer());
    for (std::size_t i = 0; i < d.size(); ++i) o[i] = double(d[i]) <= r * r;
    return out;
}

Image erode(const Image& mask, double r) {
    const auto d = squaredDistance(mask, false);
    Image out = like(mask);
    auto& o = std::get<std::vector<std::uint8_t>>(out.buffer());
    for (std::size_t i = 0; i < d.size(); ++i) o[i] = double(d[i]) > r * r;
    return out;
}

Image closing(const Image& m, double r) { return erode(dilate(m, r), r); }
Image opening(const Image& m, double r) { return dilate(erode(m, r), r); }

Image largestComponent(const Image& mask, int* components) {
    const ImageGeometry& g = mask.geometry();
    const auto& b = bits(mask);
    std::vector<std::uint8_t> seen(b.size(), 0);
    std::vector<std::uint8_t> best;
    std::size_t bestCount = 0;
    int n = 0;
    for (std::size_t i = 0; i < b.size(); ++i) {
        if (!b[i] || seen[i]) continue;
        ++n;
        std::vector<std::uint8_t> comp(b.size(), 0);
        comp[i] = 1;
        flood(g, b, 1, {i}, comp);
        std::size_t c = 0;
        for (std::size_t j = 0; j < comp.size(); ++j)
            if (comp[j]) seen[j] = 1, ++c;
        if (c > bestCount) bestCount = c, best.swap(comp);
    }
    if (components) *components = n;
    Image out = like(mask);
    if (!best.empty()) std::get<std::vector<std::uint8_t>>(out.buffer()) = std::move(best);
    return out;
}

Image fillHoles(const Image& mask) {
    const ImageGeometry& g = mask.geometry();
    const auto& b = bits(mask);
    std::vector<std::uint8_t> outside(b.size(), 0);
    std::vector<std::size_t> seeds;
    for (int z = 0; z < g.dims.z; ++z)
        for (int y = 0; y < g.dims.y; ++y)
            for (int x = 0; x < g.dims.x; ++x)
                // The border along axes that have extent (a single slice is filled in 2D).
                if ((g.dims.x > 1 && (x == 0 || x == g.dims.x - 1)) || (g.dims.y > 1 && (y == 0 || y == g.dims.y - 1)) ||
                    (g.dims.z > 1 && (z == 0 || z == g.dims.z - 1))) {
                    const std::size_t i = g.linearIndex(x, y, z);
                    if (!b[i] && !outside[i]) outside[i] = 1, seeds.push_back(i);
                }
    flood(g, b, 0, seeds, outside);
    Image out = like(mask);
    auto& o = std::get<std::vector<std::uint8_t>>(out.buffer());
    for (std::size_t i = 0; i < b.size(); ++i) o[i] = !outside[i];
    return out;
}

Image convexHullAxial(const Image& mask) {
    const ImageGeometry& g = mask.geometry();
    const auto& b = bits(mask);
    Image out = like(mask);
    auto& o = std::get<std::vector<std::uint8_t>>(out.buffer());
    for (int z = 0; z < g.dims.z; ++z) {
        // Extreme points of each row suffice for the hull (monotone chain over (x, y)).
        std::vector<glm::dvec2> pts;
        for (int y = 0; y < g.dims.y; ++y) {
            int lo = -1, hi = -1;
            for (int x = 0; x < g.dims.x; ++x)
                if (b[g.linearIndex(x, y, z)]) {
                    if (lo < 0) lo = x;
                    hi = x;
                }
            if (lo >= 0) pts.push_back({lo, y}), pts.push_back({hi, y});
        }
        if (pts.size() < 3) continue;
        std::sort(pts.begin(), pts.end(), [](const glm::dvec2& a, const glm::dvec2& c) { return a.x < c.x || (a.x == c.x && a.y < c.y); });
        auto cross = [](const glm::dvec2& o2, const glm::dvec2& a, const glm::dvec2& c) {
            return (a.x - o2.x) * (c.y - o2.y) - (a.y - o2.y) * (c.x - o2.x);
        };
        std::vector<glm::dvec2> hull(2 * pts.size());
        std::size_t k = 0;
        for (std::size_t i = 0; i < pts.size(); ++i) {
            while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
            hull[k++] = pts[i];
        }
        for (std::size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
            while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 0) --k;
            hull[k++] = pts[i - 1];
        }
        hull.resize(k - 1);
        if (hull.size() < 3) continue;
        // Fill: per row, the span between the hull edges it crosses.
        for (int y = 0; y < g.dims.y; ++y) {
            double xl = 1e30, xr = -1e30;
            for (std::size_t i = 0; i < hull.size(); ++i) {
                const glm::dvec2 a = hull[i], c = hull[(i + 1) % hull.size()];
                if ((a.y <= y && c.y >= y) || (c.y <= y && a.y >= y)) {
                    const double x = a.y == c.y ? std::min(a.x, c.x) : a.x + (y - a.y) * (c.x - a.x) / (c.y - a.y);
                    const double x2 = a.y == c.y ? std::max(a.x, c.x) : x;
                    xl = std::min(xl, x), xr = std::max(xr, x2);
                }
            }
            for (int x = std::max(0, int(std::ceil(xl))); x <= std::min(g.dims.x - 1, int(std::floor(xr))); ++x)
                o[g.linearIndex(x, y, z)] = 1;
        }
    }
    return out;
}

Image logicalAnd(const Image& a, const Image& b) {
    Image out = like(a);
    auto& o = std::get<std::vector<std::uint8_t>>(out.buffer());
    const auto &x = bits(a), &y = bits(b);
    if (x.size() != y.size()) throw Error("mask: AND of masks on different grids");
    for (std::size_t i = 0; i < x.size(); ++i) o[i] = x[i] && y[i];
    return out;
}

Image logicalNot(const Image& a) {
    Image out = like(a);
    auto& o = std::get<std::vector<std::uint8_t>>(out.buffer());
    const auto& x = bits(a);
    for (std::size_t i = 0; i < x.size(); ++i) o[i] = !x[i];
    return out;
}

std::size_t count(const Image& m) {
    const auto& b = bits(m);
    return std::size_t(std::count_if(b.begin(), b.end(), [](std::uint8_t v) { return v != 0; }));
}

double volumeMm3(const Image& m) {
    const glm::dvec3 s = m.geometry().spacing;
    return double(count(m)) * s.x * s.y * s.z;
}

Image segmentIntracranialCavity(const Image& ct, const CavityOptions& opt,
                                const std::function<void(double, const std::string&)>& progress) {
    auto report = [&](double f, const char* s) {
        if (progress) progress(f, s);
    };
    report(0.0, "bone threshold");
    // The skull is the largest bony component; the head holder and loose bits are not.
    const Image bone = largestComponent(threshold(ct, opt.boneHu, 1e9));
    report(0.15, "closing sutures and foramina");
    const Image sealed = closing(bone, opt.closingMm);
    report(0.45, "filling the skull slice by slice");
    // Inside the skull, per axial slice (the slab is open at top and bottom, so 3D filling would
    // leak through the cut): the holes of the sealed bone ring. Where the ring is open (a skull
    // defect, the foramen magnum) the holes miss the interior; that slice's bone is then closed
    // with growing radii until its holes cover most of its convex hull.
    const ImageGeometry& g = ct.geometry();
    ImageGeometry sg = g;
    sg.dims.z = 1;
    const std::size_t plane = std::size_t(g.dims.x) * g.dims.y;
    Image inside(g, PixelType::UInt8, Modality::Mask);
    auto& ib = std::get<std::vector<std::uint8_t>>(inside.buffer());
    const auto& sb = bits(sealed);
    // The calvarium (the upper half of the skull's extent) is a convex shell: where even a wide
    // closing leaves its ring open (a craniotomy defect), the slice's convex hull is the cavity's
    // outline. The skull base is not convex; there the best closing's holes are kept.
    int zTop = -1, zBottom = g.dims.z;
    for (int z = 0; z < g.dims.z; ++z)
        if (std::find(sb.begin() + std::ptrdiff_t(plane * std::size_t(z)), sb.begin() + std::ptrdiff_t(plane * std::size_t(z + 1)),
                      std::uint8_t(1)) != sb.begin() + std::ptrdiff_t(plane * std::size_t(z + 1)))
            zTop = std::max(zTop, z), zBottom = std::min(zBottom, z);
    const int zCalvarium = (zTop + zBottom) / 2;
    for (int z = 0; z < g.dims.z; ++z) {
        const std::size_t b0 = plane * std::size_t(z);
        const Image slice(sg, std::vector<std::uint8_t>(sb.begin() + std::ptrdiff_t(b0), sb.begin() + std::ptrdiff_t(b0 + plane)));
        const Image hull = logicalAnd(convexHullAxial(slice), logicalNot(slice));
        const std::size_t hullArea = count(hull);
        if (hullArea == 0) continue;
        Image best;
        std::size_t bestCount = 0;
        for (double r : {0.0, 4.0, 8.0, 12.0, 16.0, 24.0}) {
            const Image ring = r > 0 ? closing(slice, r) : slice;
            Image holes = logicalAnd(fillHoles(ring), logicalNot(ring));
            const std::size_t n = count(holes);
            if (n > bestCount) bestCount = n, best = std::move(holes);
            if (double(n) >= opt.openRingFraction * double(hullArea)) break;
        }
        const bool useHull = double(bestCount) < opt.openRingFraction * double(hullArea) && z >= zCalvarium;
        const auto& src = bits(useHull ? hull : (bestCount ? best : hull));
        if (!useHull && bestCount == 0) continue;
        std::copy(src.begin(), src.end(), ib.begin() + std::ptrdiff_t(b0));
    }
    const Image soft = logicalAnd(inside, threshold(ct, opt.softLoHu, opt.softHiHu));
    report(0.6, "opening thin leaks");
    const Image opened = opening(soft, opt.openingMm);
    report(0.85, "largest interior component");
    int parts = 0;
    Image cavity = largestComponent(opened, &parts);
    cavity = fillHoles(cavity);
    if (volumeMm3(cavity) < 500e3) // an adult cavity is ~1.2–1.7 litres
        throw Error("cavity segmentation found only " + std::to_string(int(volumeMm3(cavity) / 1000)) +
                    " ml inside the skull: is this a head CT in HU?");
    report(1.0, "cavity segmented");
    return cavity;
}

Image resampleMask(const Image& mask, const ImageGeometry& grid, const std::function<glm::dvec3(const glm::dvec3&)>& toMask) {
    Image out(grid, PixelType::UInt8, Modality::Mask);
    auto& o = std::get<std::vector<std::uint8_t>>(out.buffer());
    const auto& b = bits(mask);
    const ImageGeometry& mg = mask.geometry();
    for (int z = 0; z < grid.dims.z; ++z)
        for (int y = 0; y < grid.dims.y; ++y)
            for (int x = 0; x < grid.dims.x; ++x) {
                const glm::dvec3 q = mg.patientToIndex(toMask(grid.indexToPatient({x, y, z})));
                const glm::ivec3 n(glm::round(q));
                if (mg.containsIndex(n)) o[grid.linearIndex(x, y, z)] = b[mg.linearIndex(n.x, n.y, n.z)];
            }
    return out;
}

Overlap overlap(const Image& a, const Image& b) {
    const auto &x = bits(a), &y = bits(b);
    if (x.size() != y.size()) throw Error("mask: overlap of masks on different grids");
    std::size_t na = 0, nb = 0, both = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        na += x[i] != 0, nb += y[i] != 0, both += x[i] && y[i];
    }
    Overlap o;
    o.inside = na ? double(both) / double(na) : 0;
    o.dice = na + nb ? 2.0 * double(both) / double(na + nb) : 0;
    return o;
}

} // namespace trephine::brain
