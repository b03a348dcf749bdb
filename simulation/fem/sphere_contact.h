// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// A sphere (the tool's head) against a body's outer-surface triangles, as prescribed
/// displacements of the surface nodes it pushes: the contact of reference 5.3.3, in phases that
/// a backend runs where the FEM's state lives. The CPU backend calls each phase in a loop; the
/// CUDA backend runs the first as a grid over the triangles and the rest in one block (a tool
/// touches tens to hundreds of triangles), inside the batch's CUDA graph. One implementation,
/// two dispatchers: the same numbers either way, up to the order of floating-point sums.
///
/// Per batch, from the displacements u the last batch left:
///  1. near: the triangles whose bounding box lies within keep + 1 mm of the sphere (keep =
///     radius + releaseMm) go on a list;
///  2. up to four rounds: each penetrating triangle asks its free nodes to move by the push that
///     takes its closest point onto the sphere; each node takes the largest request (ties: the
///     lowest triangle index, as a loop over the triangles in order does) and moves; a node shared
///     by several triangles settles in a few rounds;
///  3. hold: a pushed node, or one held last batch whose triangles are still within keep, is
///     prescribed at its new place, moved at most maxMoveMm from where it was (a tool that jumps
///     in dents the tissue over a few batches);
///  4. release: the nodes held last batch and not now are freed.
/// The reaction force is then the elastic force on the held nodes, read back with the batch.
///
/// Units: positions mm (the body's frame), displacements u and targets m (the solver's).
#include <climits>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/core/hd.h"
#include "simulation/fem/tled_kernels.h"

namespace trephine::fem {

/// The tool's sphere and the contact's settings for one batch (mm).
struct ContactTool {
    glm::dvec3 centre{0.0};
    double radius = 0.0;
    double releaseMm = 0.1; ///< a held node is released once its triangles are this far from the sphere
    double maxMoveMm = 0.1; ///< the farthest a node is moved in one batch
    int present = 0;        ///< 0: nothing touches (every held node is released)
};

/// Counters the phases share (one per body, on the backend).
struct ContactCounters {
    int nearCount = 0;
    int heldCount[2] = {0, 0}; ///< held[batch & 1] is this batch's list
    int batch = 0;             ///< batches so far (stamps: heldStamp[v] == batch means held now)
    int any = 0;               ///< a round moved something
};

/// The contact's arrays: the surface (read-only) and the per-node and per-triangle scratch,
/// host or device pointers. Surface nodes are numbered 0..S-1 ("slots"); node[s] is the FEM node.
struct ContactView {
    const glm::ivec3* tris = nullptr; ///< over slots, outward
    const int* node = nullptr;
    const glm::dvec3* restMm = nullptr;
    const unsigned char* fixed = nullptr; ///< held by the body (never pushed)
    int T = 0, S = 0;
    // Per slot.
    glm::dvec3 *p = nullptr, *from = nullptr;
    unsigned long long* reqKey = nullptr; ///< the largest request's |push|² as ordered bits
    int* reqTri = nullptr;                ///< the lowest triangle with that request
    unsigned char *pushed = nullptr, *close = nullptr;
    int *heldStamp = nullptr, *claimStamp = nullptr;
    int* held[2] = {nullptr, nullptr}; ///< held slot lists, this batch's and last batch's
    // Per near triangle.
    int* nearList = nullptr;
    glm::dvec3* nearPush = nullptr;
    unsigned long long* nearKey = nullptr;
    ContactCounters* c = nullptr;
};

// ---- The few atomics the phases need, sequential on the host (the CPU runs them in order).
TREPHINE_HD int contactAppend(int* count) {
#if defined(__CUDA_ARCH__)
    return atomicAdd(count, 1);
#else
    return (*count)++;
#endif
}
TREPHINE_HD void contactMax(unsigned long long* p, unsigned long long v) {
#if defined(__CUDA_ARCH__)
    atomicMax(p, v);
#else
    if (v > *p) *p = v;
#endif
}
TREPHINE_HD void contactMin(int* p, int v) {
#if defined(__CUDA_ARCH__)
    atomicMin(p, v);
#else
    if (v < *p) *p = v;
#endif
}
/// True for the first caller in batch `b` (the stamp becomes b).
TREPHINE_HD bool contactClaim(int* stamp, int b) {
#if defined(__CUDA_ARCH__)
    return atomicExch(stamp, b) != b;
#else
    if (*stamp == b) return false;
    *stamp = b;
    return true;
#endif
}
/// A non-negative double's bits, which order as the doubles do.
TREPHINE_HD unsigned long long contactKey(double v) {
#if defined(__CUDA_ARCH__)
    return static_cast<unsigned long long>(__double_as_longlong(v));
#else
    unsigned long long k;
    __builtin_memcpy(&k, &v, sizeof k);
    return k;
#endif
}

/// Closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5:
/// the Voronoi regions of the vertices and edges).
TREPHINE_HD glm::dvec3 closestPointOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
    const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return a;
    const glm::dvec3 bp = p - b;
    const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
    const glm::dvec3 cp = p - c;
    const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    const double den = 1.0 / (va + vb + vc);
    return a + ab * (vb * den) + ac * (vc * den);
}

TREPHINE_HD glm::dvec3 contactPosition(const ContactView& v, const glm::dvec3* u, int s) { return v.restMm[s] + u[v.node[s]] * 1e3; }

/// Phase 1, triangle t: on the near list when its box lies within keep + 1 mm of the sphere.
TREPHINE_HD void contactNear(const ContactView& v, const ContactTool& tool, const glm::dvec3* u, int t) {
    const glm::ivec3 f = v.tris[t];
    const glm::dvec3 a = contactPosition(v, u, f.x), b = contactPosition(v, u, f.y), c = contactPosition(v, u, f.z);
    const glm::dvec3 lo = glm::min(glm::min(a, b), c), hi = glm::max(glm::max(a, b), c);
    const glm::dvec3 d = glm::max(glm::max(lo - tool.centre, tool.centre - hi), glm::dvec3(0.0));
    if (glm::length(d) <= tool.radius + tool.releaseMm + 1.0) v.nearList[contactAppend(&v.c->nearCount)] = t;
}

/// Phase 2 start, near triangle i: its nodes' scratch from u (every writer writes the same).
TREPHINE_HD void contactReset(const ContactView& v, const glm::dvec3* u, int i) {
    const glm::ivec3 f = v.tris[v.nearList[i]];
    for (int k = 0; k < 3; ++k) {
        const int s = f[k];
        v.p[s] = v.from[s] = contactPosition(v, u, s);
        v.reqKey[s] = 0;
        v.reqTri[s] = INT_MAX;
        v.pushed[s] = v.close[s] = 0;
    }
}

/// A round, step a, near triangle i: its push (kept in nearPush/nearKey; key 0: none), the
/// close marks, and its bid for its free nodes.
TREPHINE_HD void contactRequest(const ContactView& v, const ContactTool& tool, int i) {
    const glm::ivec3 f = v.tris[v.nearList[i]];
    const glm::dvec3 a = v.p[f.x], b = v.p[f.y], cc = v.p[f.z];
    const glm::dvec3 q = closestPointOnTriangle(tool.centre, a, b, cc);
    const double d = glm::length(q - tool.centre), r = tool.radius;
    v.nearKey[i] = 0;
    if (d < r + tool.releaseMm)
        for (int k = 0; k < 3; ++k) v.close[f[k]] = 1;
    if (d >= r - 1e-9) return;
    // Push the closest point radially out to the sphere, unless the tool has sunk past this
    // triangle (the centre behind its plane, the triangle facing away from the centre, or the
    // centre on it): then inward, to the sphere's far side. The flank of a dent wrapped round the
    // sphere also has the centre behind its plane but faces sideways; pushed "through", it
    // dragged the 1M brain's flanks in until elements inverted (BrainContact.AFlank…).
    glm::dvec3 nOut = glm::cross(b - a, cc - a);
    nOut = glm::length(nOut) > 0 ? glm::normalize(nOut) : glm::dvec3(0, 0, 1);
    const double h = glm::dot(tool.centre - q, nOut);
    const bool sunk = h <= 1e-6 && (d < 1e-9 || glm::dot(q - tool.centre, nOut) > 0.5 * d);
    const glm::dvec3 push = !sunk ? (q - tool.centre) / d * (r - d) : -nOut * (r - h);
    const unsigned long long key = contactKey(glm::dot(push, push));
    bool bid = false;
    for (int k = 0; k < 3; ++k)
        if (!v.fixed[f[k]]) {
            bid = true;
            if (key > 0) contactMax(&v.reqKey[f[k]], key);
        }
    if (!bid) return;
    v.c->any = 1;
    v.nearPush[i] = push;
    v.nearKey[i] = key;
}

/// Step b: among the largest bids for a node, the lowest triangle.
TREPHINE_HD void contactPick(const ContactView& v, int i) {
    const unsigned long long key = v.nearKey[i];
    if (key == 0) return;
    const int t = v.nearList[i];
    const glm::ivec3 f = v.tris[t];
    for (int k = 0; k < 3; ++k)
        if (!v.fixed[f[k]] && v.reqKey[f[k]] == key) contactMin(&v.reqTri[f[k]], t);
}

/// Step c: the winning triangle moves the node (and clears its bid for the next round).
TREPHINE_HD void contactApply(const ContactView& v, int i) {
    if (v.nearKey[i] == 0) return;
    const int t = v.nearList[i];
    const glm::ivec3 f = v.tris[t];
    for (int k = 0; k < 3; ++k) {
        const int s = f[k];
        if (v.fixed[s] || v.reqTri[s] != t) continue;
        v.p[s] += v.nearPush[i];
        v.pushed[s] = 1;
        v.reqKey[s] = 0;
        v.reqTri[s] = INT_MAX;
    }
}

/// Phase 3, near triangle i (batch b): prescribe its pushed or still-close held nodes, once each.
TREPHINE_HD void contactHold(const ContactView& v, const ContactTool& tool, const glm::dvec3* u, unsigned* flags, glm::dvec3* targets,
                             int i, int b) {
    const glm::ivec3 f = v.tris[v.nearList[i]];
    for (int k = 0; k < 3; ++k) {
        const int s = f[k];
        if (v.fixed[s] || !contactClaim(&v.claimStamp[s], b)) continue;
        const bool wasHeld = v.heldStamp[s] == b - 1;
        if (!(v.pushed[s] || (wasHeld && v.close[s]))) continue;
        glm::dvec3 move = v.p[s] - v.from[s];
        const double len = glm::length(move);
        if (len > tool.maxMoveMm) move *= tool.maxMoveMm / len;
        const int n = v.node[s];
        flags[n] = kNodeConstrained;
        targets[n] = u[n] + move * 1e-3;
        v.heldStamp[s] = b;
        v.held[b & 1][contactAppend(&v.c->heldCount[b & 1])] = s;
    }
}

/// Phase 4, entry k of last batch's held list: freed when this batch did not hold it.
TREPHINE_HD void contactRelease(const ContactView& v, unsigned* flags, int k, int b) {
    const int s = v.held[(b - 1) & 1][k];
    if (v.heldStamp[s] != b) flags[v.node[s]] = kNodeFree;
}

/// A body's contact surface as the solver is given it (uploaded once).
struct ContactSurface {
    std::vector<glm::ivec3> tris;       ///< over slots, outward
    std::vector<int> node;              ///< slot → FEM node
    std::vector<glm::dvec3> restMm;     ///< slot's rest position (mm)
    std::vector<unsigned char> fixed;   ///< slot's node is held by the body
};

/// What a batch of contact reads back.
struct ContactResult {
    glm::dvec3 force{0.0};        ///< elastic force of the tissue on the held nodes (N)
    double maxDisplacementMm = 0; ///< the largest nodal displacement
    int heldNodes = 0;
};

/// The contact's arrays in host memory (the CPU backend's, a test's).
struct HostContact {
    ContactSurface surface;
    std::vector<glm::dvec3> p, from, nearPush;
    std::vector<unsigned long long> reqKey, nearKey;
    std::vector<int> reqTri, heldStamp, claimStamp, held0, held1, nearList;
    std::vector<unsigned char> pushed, close;
    ContactCounters counters;
    void set(const ContactSurface& s) {
        surface = s;
        const std::size_t S = s.node.size(), T = s.tris.size();
        p.assign(S, glm::dvec3(0.0));
        from = p;
        reqKey.assign(S, 0);
        reqTri.assign(S, INT_MAX);
        heldStamp.assign(S, -2);
        claimStamp.assign(S, -2);
        held0.assign(S, 0);
        held1.assign(S, 0);
        pushed.assign(S, 0);
        close.assign(S, 0);
        nearList.assign(T, 0);
        nearPush.assign(T, glm::dvec3(0.0));
        nearKey.assign(T, 0);
        counters = ContactCounters{};
    }
    ContactView view() {
        ContactView v;
        v.tris = surface.tris.data();
        v.node = surface.node.data();
        v.restMm = surface.restMm.data();
        v.fixed = surface.fixed.data();
        v.T = int(surface.tris.size());
        v.S = int(surface.node.size());
        v.p = p.data();
        v.from = from.data();
        v.reqKey = reqKey.data();
        v.reqTri = reqTri.data();
        v.pushed = pushed.data();
        v.close = close.data();
        v.heldStamp = heldStamp.data();
        v.claimStamp = claimStamp.data();
        v.held[0] = held0.data();
        v.held[1] = held1.data();
        v.nearList = nearList.data();
        v.nearPush = nearPush.data();
        v.nearKey = nearKey.data();
        v.c = &counters;
        return v;
    }
    /// The FEM nodes held by the last batch, in the order they were taken.
    std::vector<int> heldNodes() const {
        const std::vector<int>& h = (counters.batch & 1) ? held1 : held0;
        std::vector<int> out;
        for (int k = 0; k < counters.heldCount[counters.batch & 1]; ++k) out.push_back(surface.node[std::size_t(h[std::size_t(k)])]);
        return out;
    }
};

/// The whole contact in order, on one thread (the CPU backend; a test's reference).
inline void contactSequential(const ContactView& v, const ContactTool& tool, const glm::dvec3* u, unsigned* flags, glm::dvec3* targets) {
    const int b = v.c->batch + 1;
    v.c->heldCount[b & 1] = 0;
    v.c->nearCount = 0;
    if (tool.present && tool.radius > 0) {
        for (int t = 0; t < v.T; ++t) contactNear(v, tool, u, t);
        const int n = v.c->nearCount;
        for (int i = 0; i < n; ++i) contactReset(v, u, i);
        for (int round = 0; round < 4; ++round) {
            v.c->any = 0;
            for (int i = 0; i < n; ++i) contactRequest(v, tool, i);
            if (!v.c->any) break;
            for (int i = 0; i < n; ++i) contactPick(v, i);
            for (int i = 0; i < n; ++i) contactApply(v, i);
        }
        for (int i = 0; i < n; ++i) contactHold(v, tool, u, flags, targets, i, b);
    }
    for (int k = 0; k < v.c->heldCount[(b - 1) & 1]; ++k) contactRelease(v, flags, k, b);
    v.c->batch = b;
}

} // namespace trephine::fem
