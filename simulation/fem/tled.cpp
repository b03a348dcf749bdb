// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/fem/tled.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace trephine::fem {

const char* toString(Assembly a) {
    switch (a) {
    case Assembly::Atomic: return "atomic";
    case Assembly::Gather: return "gather";
    case Assembly::Ell: return "ell";
    case Assembly::SlicedEll: return "sliced-ell";
    case Assembly::Tiled: return "tiled";
    }
    return "?";
}

Assembly assemblyFromString(const std::string& s) {
    for (Assembly a : {Assembly::Atomic, Assembly::Gather, Assembly::Ell, Assembly::SlicedEll, Assembly::Tiled})
        if (s == toString(a)) return a;
    throw Error("unknown assembly '" + s + "' (atomic, gather, ell, sliced-ell, tiled)");
}

std::size_t TledModel::slotCount(Assembly a) const {
    switch (a) {
    case Assembly::Atomic: return restPositions.size();
    case Assembly::Gather: return tets.size() * 4;
    case Assembly::Ell: return std::size_t(ellWidth) * restPositions.size();
    case Assembly::SlicedEll: return sliceOffset.empty() ? 0 : std::size_t(sliceOffset.back());
    case Assembly::Tiled: return tileOffset.empty() ? 0 : std::size_t(tileOffset.back());
    }
    return 0;
}

double TledModel::bytesPerElement(Assembly a) const {
    const double E = double(tets.size()), N = double(restPositions.size());
    double bytes = E * (16 + 36 + 4 + 8) + N * (24 * 2 + 4 + 4 + 12 + 24); // elements; u, aux (double), mass, flags, ext, target
    switch (a) {
    case Assembly::Atomic: bytes += N * 12; break;
    case Assembly::Gather: bytes += E * 4 * 12 + (N + 1) * 4 + E * 4 * 4; break;
    case Assembly::Ell: bytes += double(slotCount(a)) * 12 + E * 4 * 4; break;
    case Assembly::SlicedEll: bytes += double(slotCount(a)) * 12 + E * 4 * 4 + double(sliceOffset.size() + sliceWidth.size()) * 4; break;
    case Assembly::Tiled: bytes += double(slotCount(a)) * (12 + 4 + 4) + E * 4 * 4 + double(tileOffset.size() + N + 1) * 4; break;
    }
    return bytes / E;
}

double TledModel::bytesPerStep(Assembly a) const {
    const double E = double(tets.size()), N = double(restPositions.size());
    // Element phase: connectivity, Dm⁻¹, V0, Lamé (64 B) + four displacements (4 × 24 B, double)
    // + four forces out (48 B).
    double bytes = E * (64 + 96 + 48);
    // Node phase: u, aux (double), mass, flags, external force in; u, aux out.
    bytes += N * (24 + 24 + 4 + 4 + 12 + 24 + 24);
    switch (a) {
    case Assembly::Atomic: bytes += E * 48 /* read half of the RMW */ + N * (12 + 12); break;
    case Assembly::Gather: bytes += E * 4 * (12 + 4) + N * 4; break;
    case Assembly::Ell: bytes += double(slotCount(a)) * 12 + E * 4 * 4; break;
    case Assembly::SlicedEll: bytes += double(slotCount(a)) * 12 + E * 4 * 4 + N / 32 * 8; break;
    // Partials written and read, their corner lists and the nodes' partial lists read.
    case Assembly::Tiled: bytes += double(slotCount(a)) * (12 + 12 + 4 + 4) + E * 4 * 4 + N * 4; break;
    }
    return bytes;
}

namespace {
/// Tiled assembly: per tile its distinct nodes in ascending order (one partial each) with their
/// local corners in element order, and per node its partials in tile order. Each node's force is
/// then its corners summed tile by tile in element order.
void buildTiles(TledModel& m) {
    const std::size_t E = m.tets.size(), N = m.restPositions.size(), tiles = (E + kTileElements - 1) / kTileElements;
    m.tileOffset.assign(tiles + 1, 0);
    m.partialCornerOffset.assign(1, 0);
    m.partialCorner.clear();
    m.partialCorner.reserve(E * 4);
    std::vector<std::int32_t> partialNode;
    std::vector<std::pair<std::int32_t, std::int32_t>> corners; // (node, local corner)
    for (std::size_t t = 0; t < tiles; ++t) {
        corners.clear();
        const std::size_t e0 = t * kTileElements, e1 = std::min(E, e0 + kTileElements);
        for (std::size_t e = e0; e < e1; ++e)
            for (int k = 0; k < 4; ++k) corners.push_back({m.tets[e][k], std::int32_t((e - e0) * 4 + std::size_t(k))});
        std::sort(corners.begin(), corners.end()); // by node, then local corner (element order)
        for (std::size_t i = 0; i < corners.size(); ++i) {
            if (i == 0 || corners[i].first != corners[i - 1].first) {
                if (i > 0) m.partialCornerOffset.push_back(std::int32_t(m.partialCorner.size()));
                partialNode.push_back(corners[i].first);
            }
            m.partialCorner.push_back(corners[i].second);
        }
        if (!corners.empty()) m.partialCornerOffset.push_back(std::int32_t(m.partialCorner.size()));
        m.tileOffset[t + 1] = std::int32_t(partialNode.size());
    }
    const std::size_t P = partialNode.size();
    m.nodePartialOffset.assign(N + 1, 0);
    for (std::int32_t n : partialNode) ++m.nodePartialOffset[std::size_t(n) + 1];
    for (std::size_t n = 0; n < N; ++n) m.nodePartialOffset[n + 1] += m.nodePartialOffset[n];
    m.nodePartial.assign(P, 0);
    std::vector<std::int32_t> fill(m.nodePartialOffset.begin(), m.nodePartialOffset.end() - 1);
    for (std::size_t p = 0; p < P; ++p) m.nodePartial[std::size_t(fill[std::size_t(partialNode[p])]++)] = std::int32_t(p);
}
} // namespace

TledModel buildTledModel(const TetMesh& mesh, const std::vector<Tissue>& tissues, float massScaledStep) {
    if (tissues.empty()) throw Error("FEM: no tissue parameters");
    for (const Tissue& t : tissues) {
        if (!(t.youngsModulus > 0) || !(t.density > 0))
            throw Error("FEM: Young's modulus and density must be positive");
        if (!(t.poissonRatio > -1.0f && t.poissonRatio < 0.5f))
            throw Error("FEM: Poisson ratio " + std::to_string(t.poissonRatio) + " outside (-1, 0.5)");
    }
    mesh.validate("FEM mesh", 0.0);
    TledModel m;
    const std::size_t E = mesh.tets.size(), N = mesh.positions.size();
    m.tets = mesh.tets;
    m.restPositions.resize(N);
    for (std::size_t i = 0; i < N; ++i) m.restPositions[i] = mesh.positions[i] * 1e-3f; // mm → m
    m.DmInv.resize(E);
    m.volume.resize(E);
    m.lame.resize(E);
    m.mass.assign(N, 0.0f);
    float dtCrit = std::numeric_limits<float>::max(), minEdge = std::numeric_limits<float>::max();
    double restMass = 0, addedMass = 0;
    for (std::size_t e = 0; e < E; ++e) {
        const glm::ivec4 t = m.tets[e];
        const glm::dvec3 X0(m.restPositions[std::size_t(t.x)]), X1(m.restPositions[std::size_t(t.y)]),
            X2(m.restPositions[std::size_t(t.z)]), X3(m.restPositions[std::size_t(t.w)]);
        const glm::dmat3 Dm(X1 - X0, X2 - X0, X3 - X0);
        const double V0 = glm::determinant(Dm) / 6.0;
        if (!(V0 > 0)) throw Error("FEM: element " + std::to_string(e) + " is inverted or degenerate");
        m.DmInv[e] = glm::mat3(glm::inverse(Dm));
        m.volume[e] = float(V0);
        const std::size_t label = mesh.labels.empty() ? 0 : mesh.labels[e];
        const Tissue& tis = tissues[std::min(label, tissues.size() - 1)];
        m.lame[e] = lameFromYoung(tis.youngsModulus, tis.poissonRatio);
        for (int a = 0; a < 4; ++a) m.mass[std::size_t(t[a])] += float(tis.density * V0 / 4.0);
        // Stable step: smallest altitude / dilatational wave speed.
        const glm::dvec3 P[4] = {X0, X1, X2, X3};
        double maxArea = 0;
        for (const auto& f : kTetFaces) {
            maxArea = std::max(maxArea, 0.5 * glm::length(glm::cross(P[f[1]] - P[f[0]], P[f[2]] - P[f[0]])));
            for (int i = 0; i < 3; ++i)
                minEdge = std::min(minEdge, float(glm::length(P[f[(i + 1) % 3]] - P[f[i]])));
        }
        const double h = 3.0 * V0 / maxArea;
        const double c = std::sqrt((m.lame[e].lambda + 2.0 * m.lame[e].mu) / tis.density);
        double crit = h / c;
        restMass += tis.density * V0;
        double elemMass = tis.density * V0;
        if (massScaledStep > 0 && crit < massScaledStep) {
            // Selective mass scaling: a sliver's density raised by (target / its step)² gives it
            // the target step; its nodes gain the extra mass.
            const double scale = double(massScaledStep) / crit;
            const double extra = tis.density * V0 * (scale * scale - 1.0);
            for (int a = 0; a < 4; ++a) m.mass[std::size_t(t[a])] += float(extra / 4.0);
            addedMass += extra;
            elemMass += extra;
            ++m.massScaledElements;
            crit = massScaledStep;
        }
        m.elementCriticalStep.push_back(float(crit));
        m.elementMass.push_back(float(elemMass));
        dtCrit = std::min(dtCrit, float(crit));
    }
    m.baseMass = m.mass;
    m.addedMassFraction = restMass > 0 ? addedMass / restMass : 0.0;
    m.criticalTimeStep = dtCrit;
    m.minEdge = minEdge;

    // CSR incidence (node → element corners), in element order.
    m.incidenceOffset.assign(N + 1, 0);
    for (const glm::ivec4& t : m.tets)
        for (int a = 0; a < 4; ++a) ++m.incidenceOffset[std::size_t(t[a]) + 1];
    for (std::size_t n = 0; n < N; ++n) m.incidenceOffset[n + 1] += m.incidenceOffset[n];
    m.incidence.resize(E * 4);
    std::vector<std::int32_t> fill(m.incidenceOffset.begin(), m.incidenceOffset.end() - 1);
    std::vector<std::int32_t> rank(E * 4); // position of corner e*4+a within its node's list
    for (std::size_t e = 0; e < E; ++e)
        for (int a = 0; a < 4; ++a) {
            const auto n = std::size_t(m.tets[e][a]);
            rank[e * 4 + std::size_t(a)] = fill[n] - m.incidenceOffset[n];
            m.incidence[std::size_t(fill[n]++)] = std::int32_t(e * 4 + std::size_t(a));
        }
    for (std::size_t n = 0; n < N; ++n) {
        const int val = m.incidenceOffset[n + 1] - m.incidenceOffset[n];
        if (val == 0) throw Error("FEM mesh: vertex " + std::to_string(n) + " belongs to no tetrahedron");
        m.ellWidth = std::max(m.ellWidth, val);
    }
    // ELL (reference Fig. 5.9): slot k of node n at k*N + n, so node threads read coalesced.
    m.ellSlot.resize(E * 4);
    for (std::size_t c = 0; c < E * 4; ++c) m.ellSlot[c] = rank[c] * std::int32_t(N) + m.tets[c / 4][int(c % 4)];
    // Sliced ELL: 32-node slices, each as wide as its own largest valence.
    const std::size_t slices = (N + 31) / 32;
    m.sliceWidth.assign(slices, 0);
    m.sliceOffset.assign(slices + 1, 0);
    for (std::size_t n = 0; n < N; ++n)
        m.sliceWidth[n / 32] = std::max(m.sliceWidth[n / 32], m.incidenceOffset[n + 1] - m.incidenceOffset[n]);
    for (std::size_t s = 0; s < slices; ++s) m.sliceOffset[s + 1] = m.sliceOffset[s] + m.sliceWidth[s] * 32;
    m.slicedSlot.resize(E * 4);
    for (std::size_t c = 0; c < E * 4; ++c) {
        const auto n = std::size_t(m.tets[c / 4][int(c % 4)]);
        m.slicedSlot[c] = m.sliceOffset[n / 32] + rank[c] * 32 + std::int32_t(n % 32);
    }
    buildTiles(m);
    return m;
}

// ---- CPU backend ------------------------------------------------------------------------------

namespace {

class CpuBackend final : public FemBackend {
  public:
    const char* name() const override { return "cpu"; }
    void upload(const TledModel& model, const FemOptions& opt) override {
        m = &model;
        o = opt;
        const std::size_t N = model.restPositions.size(), E = model.tets.size();
        nodeForce.assign(N, glm::vec3(0));
        elemForce.assign(opt.assembly == Assembly::Gather ? E * 4 : 0, glm::vec3(0));
        partial.assign(opt.assembly == Assembly::Tiled ? model.slotCount(Assembly::Tiled) : 0, glm::vec3(0));
        slots.assign(opt.assembly == Assembly::Ell || opt.assembly == Assembly::SlicedEll ? model.slotCount(opt.assembly) : 0,
                     glm::vec3(0));
        flags.assign(N, kNodeFree);
        targets.assign(N, glm::dvec3(0));
        ext.assign(N, glm::vec3(0));
        mass = model.mass;
        stepScale.assign(E, 1.0f);
        elementSteps.clear();
#ifdef _OPENMP
        if (opt.threads > 0) omp_set_num_threads(opt.threads);
#endif
    }
    void setState(const FemState& st) override { s = st; }
    void setMasses(const std::vector<float>& m2) override { mass = m2; }
    void getMasses(std::vector<float>& out) override { out = mass; }
    void getState(FemState& st) override { st = s; }
    void saveSnapshot(Snapshot slot) override { snap[int(slot)] = s; }
    void restoreSnapshot(Snapshot slot) override { s = snap[int(slot)]; }
    GuardSums guard(const GuardQuery& q) override {
        const FemState& st = q.source < 0 ? s : snap[q.source];
        const bool probe = q.probeTargets;
        auto disp = [&](std::size_t n) { return probe ? probedDisplacement(st.u[n], flags[n], targets[n]) : st.u[n]; };
        const auto N = std::int64_t(st.u.size()), E = std::int64_t(m->tets.size());
        double kinetic = 0, strain = 0, maxU2 = 0;
        int nonFinite = 0, inverted = 0;
        float crit = 3.0e38f, scaled = 3.0e38f;
        if (q.keepElementSteps) elementSteps.resize(std::size_t(E)); // every entry written below
#pragma omp parallel for reduction(+ : kinetic, nonFinite) reduction(max : maxU2) schedule(static)
        for (std::int64_t ii = 0; ii < N; ++ii) {
            const auto n = std::size_t(ii);
            const glm::dvec3 u = disp(n);
            const bool finite = finiteDisplacement(u);
            nonFinite += finite ? 0 : 1;
            if (finite) maxU2 = std::max(maxU2, glm::dot(u, u));
            kinetic += nodeKinetic(u, st.aux[n], mass[n], q.dt, o.integrator);
        }
#pragma omp parallel for reduction(+ : strain, inverted) reduction(min : crit, scaled) schedule(static)
        for (std::int64_t ee = 0; ee < E; ++ee) {
            const auto e = std::size_t(ee);
            const glm::ivec4 t = m->tets[e];
            const auto a = std::size_t(t.x), b = std::size_t(t.y), c = std::size_t(t.z), d = std::size_t(t.w);
            const bool all = flags[a] == kNodeConstrained && flags[b] == kNodeConstrained && flags[c] == kNodeConstrained &&
                             flags[d] == kNodeConstrained;
            const ElementGuard g = elementGuard(disp(a), disp(b), disp(c), disp(d), m->DmInv[e], m->volume[e], m->lame[e], o.stress,
                                                m->elementCriticalStep[e], all);
            strain += g.strain;
            inverted += g.inverted;
            crit = std::min(crit, g.step);
            scaled = std::min(scaled, g.step * stepScale[e]);
            if (q.keepElementSteps) elementSteps[e] = g.step;
        }
        GuardSums r;
        r.kinetic = kinetic;
        r.strain = strain;
        r.nonFinite = nonFinite;
        r.inverted = inverted;
        r.criticalStep = crit;
        r.scaledStep = scaled;
        r.maxDisplacement2 = maxU2;
        return r;
    }
    MassScaling rescaleMasses(float target, bool wasScaled) override {
        MassScaling r;
        if (elementSteps.size() != m->tets.size()) return r;
        // Per element, its corner share; per node, the gather the CUDA backend runs (the same sums).
        cornerMass.resize(m->tets.size());
        for (std::size_t e = 0; e < m->tets.size(); ++e) {
            const double extra = dynamicExtraMass(elementSteps[e], target, m->elementMass[e], stepScale[e]);
            const bool needs = elementSteps[e] < target;
            cornerMass[e] = needs ? float(extra / 4.0) : 0.0f;
            if (!needs) continue;
            r.addedKg += extra;
            ++r.scaledElements;
        }
        if (r.scaledElements > 0 || wasScaled) {
            mass.resize(m->baseMass.size());
            for (std::size_t n = 0; n < mass.size(); ++n)
                mass[n] = scaledNodeMass(m->baseMass[n], m->incidenceOffset.data(), m->incidence.data(), cornerMass.data(), int(n));
        }
        return r;
    }
    void updateBoundary(const std::vector<BoundaryEntry>& entries) override {
        for (const BoundaryEntry& b : entries) {
            flags[std::size_t(b.node)] = b.flags;
            targets[std::size_t(b.node)] = b.target;
        }
    }
    void getDisplacements(std::vector<glm::dvec3>& out) override { out = s.u; }
    void gatherDisplacements(const std::vector<int>& nodes, std::vector<glm::dvec3>& out) override {
        out.resize(nodes.size());
        for (std::size_t k = 0; k < nodes.size(); ++k) out[k] = s.u[std::size_t(nodes[k])];
    }
    glm::dvec3 reactionForce(const std::vector<int>& nodes, double* maxDisplacement) override {
        glm::dvec3 sum(0.0);
        for (int n : nodes)
            for (int k = m->incidenceOffset[std::size_t(n)]; k < m->incidenceOffset[std::size_t(n) + 1]; ++k) {
                const int c = m->incidence[std::size_t(k)];
                sum += glm::dvec3(forcesOf(std::size_t(c / 4)).f[c % 4]);
            }
        if (maxDisplacement) {
            double mx = 0;
            for (const glm::dvec3& u : s.u) mx = std::max(mx, glm::dot(u, u));
            *maxDisplacement = std::sqrt(mx);
        }
        return sum;
    }
    const glm::dvec3* displacementBuffer() const override { return s.u.data(); }
    void setContactSurface(const ContactSurface& cs) override { contact.set(cs); }
    void contactBatch(const ContactTool* tool, int n, const StepCoefficients& c, bool readBack) override {
        if (tool) contactSequential(contact.view(), *tool, s.u.data(), flags.data(), targets.data());
        step(n, c);
        if (!readBack) return;
        const std::vector<int> held = contact.heldNodes();
        double maxM = 0;
        before = result;
        result.force = reactionForce(held, &maxM);
        result.maxDisplacementMm = maxM * 1e3;
        result.heldNodes = int(held.size());
    }
    ContactResult contactResult() override { return result; }
    ContactResult contactResultBefore() override { return before; }
    std::vector<int> heldNodes() override { return contact.heldNodes(); }
    void getBoundary(std::vector<unsigned>& f, std::vector<glm::dvec3>& t) override {
        f = flags;
        t = targets;
    }
    void setBoundary(const std::vector<unsigned>& f, const std::vector<glm::dvec3>& t,
                     const std::vector<glm::vec3>& e) override {
        flags = f;
        targets = t;
        ext = e;
    }
    void step(int n, const StepCoefficients& c) override {
        for (int i = 0; i < n; ++i) {
            elementPhase(o.assembly);
            nodePhase(c);
        }
    }
    void elasticForces(std::vector<glm::vec3>& out) override {
        const std::size_t N = m->restPositions.size();
        out.assign(N, glm::vec3(0));
        for (std::size_t e = 0; e < m->tets.size(); ++e) {
            const ElementForces f = forcesOf(e);
            for (int a = 0; a < 4; ++a) out[std::size_t(m->tets[e][a])] += f.f[a];
        }
    }

  private:
    ElementForces forcesOf(std::size_t e) const {
        const glm::ivec4 t = m->tets[e];
        return elementForces(s.u[std::size_t(t.x)], s.u[std::size_t(t.y)], s.u[std::size_t(t.z)], s.u[std::size_t(t.w)],
                             m->DmInv[e], m->volume[e], m->lame[e], o.stress);
    }
    AssemblyView assemblyView() {
        AssemblyView v;
        v.nodeForce = nodeForce.data();
        v.elemForce = elemForce.data();
        v.matrix = slots.data();
        v.incOffset = m->incidenceOffset.data();
        v.incidence = m->incidence.data();
        v.ellSlot = m->ellSlot.data();
        v.slicedSlot = m->slicedSlot.data();
        v.sliceOffset = m->sliceOffset.data();
        v.sliceWidth = m->sliceWidth.data();
        v.ellWidth = m->ellWidth;
        v.N = int(m->restPositions.size());
        v.partial = partial.data();
        v.tileOffset = m->tileOffset.data();
        v.partialCornerOffset = m->partialCornerOffset.data();
        v.partialCorner = m->partialCorner.data();
        v.nodePartialOffset = m->nodePartialOffset.data();
        v.nodePartial = m->nodePartial.data();
        return v;
    }
    // The same scatter and gather as the CUDA kernels (tled_kernels.h), dispatched once per phase.
    template <int A> void elementPhaseOf() {
        const AssemblyView v = assemblyView();
        const auto E = std::int64_t(m->tets.size());
        if constexpr (A == int(Assembly::Tiled)) {
            // A tile's corners into a local array, then its partials: what a GPU block does.
            const auto tiles = std::int64_t(m->tileOffset.size()) - 1;
#pragma omp parallel for schedule(static)
            for (std::int64_t t = 0; t < tiles; ++t) {
                glm::vec3 corners[4 * kTileElements];
                const std::int64_t e0 = t * kTileElements, e1 = std::min(E, e0 + kTileElements);
                for (std::int64_t e = e0; e < e1; ++e) {
                    const ElementForces f = forcesOf(std::size_t(e));
                    for (int k = 0; k < 4; ++k) corners[(e - e0) * 4 + k] = f.f[k];
                }
                for (int p = v.tileOffset[t]; p < v.tileOffset[t + 1]; ++p) v.partial[p] = tilePartialSum(v, corners, p);
            }
            return;
        }
#pragma omp parallel for schedule(static)
        for (std::int64_t e = 0; e < E; ++e) scatterElementForces<A>(v, int(e), m->tets[std::size_t(e)], forcesOf(std::size_t(e)));
    }
    template <int A> void nodePhaseOf(const StepCoefficients& c) {
        const AssemblyView v = assemblyView();
        const auto N = std::int64_t(m->restPositions.size());
#pragma omp parallel for schedule(static)
        for (std::int64_t ni = 0; ni < N; ++ni) {
            const auto n = std::size_t(ni);
            nodeUpdate(s.u[n], s.aux[n], gatherNodeForce<A>(v, int(ni)) + ext[n], mass[n], flags[n], targets[n], c, o.integrator);
        }
    }
    void elementPhase(Assembly a) {
        switch (a) {
        case Assembly::Atomic: elementPhaseOf<int(Assembly::Atomic)>(); break;
        case Assembly::Gather: elementPhaseOf<int(Assembly::Gather)>(); break;
        case Assembly::Ell: elementPhaseOf<int(Assembly::Ell)>(); break;
        case Assembly::SlicedEll: elementPhaseOf<int(Assembly::SlicedEll)>(); break;
        case Assembly::Tiled: elementPhaseOf<int(Assembly::Tiled)>(); break;
        }
    }
    void nodePhase(const StepCoefficients& c) {
        switch (o.assembly) {
        case Assembly::Atomic: nodePhaseOf<int(Assembly::Atomic)>(c); break;
        case Assembly::Gather: nodePhaseOf<int(Assembly::Gather)>(c); break;
        case Assembly::Ell: nodePhaseOf<int(Assembly::Ell)>(c); break;
        case Assembly::SlicedEll: nodePhaseOf<int(Assembly::SlicedEll)>(c); break;
        case Assembly::Tiled: nodePhaseOf<int(Assembly::Tiled)>(c); break;
        }
    }

    const TledModel* m = nullptr;
    FemOptions o;
    FemState s;
    FemState snap[2]; ///< Snapshot::Before, Snapshot::Checkpoint
    std::vector<glm::vec3> nodeForce, elemForce, slots, partial, ext;
    std::vector<glm::dvec3> targets;
    std::vector<unsigned> flags;
    std::vector<float> mass;         ///< in use (dynamic mass scaling changes it)
    std::vector<float> elementSteps; ///< the last guard's, when kept
    std::vector<float> cornerMass;   ///< dynamic scaling: each element's extra mass per node
    std::vector<float> stepScale;    ///< each element's step factor from its dynamic mass
    HostContact contact;             ///< tool contact (sphere_contact.h), run in order
    ContactResult result, before; ///< the last read-back and the one before it
};

} // namespace

std::unique_ptr<FemBackend> makeCpuBackend() { return std::make_unique<CpuBackend>(); }

// ---- Solver -----------------------------------------------------------------------------------

TledSolver::TledSolver(const TetMesh& mesh, std::vector<Tissue> tissues, FemOptions opt, std::unique_ptr<FemBackend> backend)
    : m_model(buildTledModel(mesh, tissues, opt.massScaledStep)), m_opt(opt), m_backend(backend ? std::move(backend) : makeCpuBackend()) {
    m_dtBase = m_dt = opt.timeStep > 0 ? opt.timeStep : opt.safety * m_model.criticalTimeStep;
    if (!(m_dt > 0) || !std::isfinite(m_dt)) throw Error("FEM: invalid time step");
    const std::size_t N = m_model.restPositions.size();
    m_flags.assign(N, kNodeFree);
    m_targets.assign(N, glm::dvec3(0)); // displacement targets
    m_external.assign(N, glm::vec3(0));
    m_nodeDirty.assign(N, 0);
    m_backend->upload(m_model, m_opt);
    FemState s;
    s.u.assign(N, glm::dvec3(0));
    s.aux.assign(N, glm::dvec3(0)); // previous displacement or velocity: at rest either way
    m_backend->setState(s);
    double vol = 0, mu = 0;
    for (std::size_t e = 0; e < m_model.tets.size(); ++e) {
        vol += m_model.volume[e];
        mu = std::max(mu, double(m_model.lame[e].mu));
    }
    // Energy floor: a body strained by 1e-3 everywhere.
    m_energyScale = mu * vol * 1e-6;
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (const glm::vec3& p : m_model.restPositions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    m_bodyDiagonal = glm::length(hi - lo);
    for (float em : m_model.elementMass) m_bodyMass += double(em);
}

TledSolver::~TledSolver() = default;

int TledSolver::substepsFor(double period) const { return std::max(1, int(std::ceil(period / m_dt - 1e-9))); }

void TledSolver::fixNodes(const std::vector<int>& nodes) {
    for (int n : nodes) {
        if (n < 0 || std::size_t(n) >= m_flags.size()) throw Error("FEM: node index " + std::to_string(n) + " out of range");
        m_flags[std::size_t(n)] = kNodeConstrained;
        m_targets[std::size_t(n)] = glm::dvec3(0);
    }
    m_boundaryDirty = true;
}

void TledSolver::markDirty(int node) {
    if (m_nodeDirty[std::size_t(node)]) return;
    m_nodeDirty[std::size_t(node)] = 1;
    m_dirtyNodes.push_back(node);
}

void TledSolver::prescribe(int node, const glm::vec3& posMm, unsigned mask) {
    if (node < 0 || std::size_t(node) >= m_flags.size()) throw Error("FEM: node index out of range");
    m_flags[std::size_t(node)] = mask & kNodeConstrained;
    for (int k = 0; k < 3; ++k)
        if (mask & (1u << k)) m_targets[std::size_t(node)][k] = double(posMm[k]) * 1e-3 - double(m_model.restPositions[std::size_t(node)][k]);
    markDirty(node);
}

void TledSolver::release(int node) {
    if (node < 0 || std::size_t(node) >= m_flags.size()) throw Error("FEM: node index out of range");
    m_flags[std::size_t(node)] = kNodeFree;
    markDirty(node);
}

void TledSolver::setExternalForce(int node, const glm::vec3& f) {
    if (node < 0 || std::size_t(node) >= m_flags.size()) throw Error("FEM: node index out of range");
    m_external[std::size_t(node)] = f;
    m_boundaryDirty = m_externalDirty = true;
}

void TledSolver::clearExternalForces() {
    std::fill(m_external.begin(), m_external.end(), glm::vec3(0));
    m_boundaryDirty = m_externalDirty = true;
}

void TledSolver::pushBoundary() {
    // A tool's contact changes a few nodes a batch: those go as a sparse update; a quarter of the
    // body or the external forces as the whole arrays.
    if (m_boundaryDirty || m_dirtyNodes.size() > m_flags.size() / 4) {
        m_backend->setBoundary(m_flags, m_targets, m_external);
    } else if (!m_dirtyNodes.empty()) {
        std::vector<BoundaryEntry> entries;
        entries.reserve(m_dirtyNodes.size());
        for (int n : m_dirtyNodes) entries.push_back({n, m_flags[std::size_t(n)], m_targets[std::size_t(n)]});
        m_backend->updateBoundary(entries);
    }
    for (int n : m_dirtyNodes) m_nodeDirty[std::size_t(n)] = 0;
    m_dirtyNodes.clear();
    m_boundaryDirty = false;
}

bool TledSolver::flungApart(const GuardSums& g) const {
    // The energy check compares with what the boundary may put in, which a sudden large prescribed
    // move makes huge. Tissue pressed flat spreads sideways (a nearly incompressible cube at 10 %
    // of its height moves its corners 1.3 diagonals), but no tissue moves a node five times
    // farther than the body is long.
    const double bound = kFlungDiagonals * m_bodyDiagonal;
    return g.maxDisplacement2 > bound * bound;
}

bool TledSolver::dynamicScaling() const { return m_opt.dynamicMassScaling && m_opt.massScaledStep > 0; }

GuardSums TledSolver::guardOf(int source, bool probeTargets, bool keepElementSteps) {
    pushBoundary(); // the guard reads the backend's flags and targets
    GuardQuery q;
    q.source = source;
    q.probeTargets = probeTargets;
    q.keepElementSteps = keepElementSteps;
    q.dt = double(m_dt);
    return m_backend->guard(q);
}

void TledSolver::rescaleMasses() {
    const MassScaling r = m_backend->rescaleMasses(m_opt.massScaledStep, m_dynScaled > 0);
    if (r.scaledElements == 0 && m_dynScaled == 0) return; // nothing was or is scaled: the masses stand
    m_dynAdded = m_bodyMass > 0 ? r.addedKg / m_bodyMass : 0.0;
    m_dynScaled = r.scaledElements;
}

bool TledSolver::step(int steps) {
    if (steps <= 0) return true;
    return advance(double(steps) * m_dt * (1.0 - 1e-6));
}

bool TledSolver::advance(double seconds) {
    bool rolledBack = false;
    if (m_opt.guardIntervalS > 0 && m_haveCheckpoint && seconds > 1e-12) {
        if (betweenGuards(seconds)) {
            // Between guards: the boundary and the steps, nothing read back.
            pushBoundary();
            const int n = std::max(1, int(std::ceil(seconds / m_dt - 1e-6)));
            m_backend->step(n, stepCoefficients(m_dt, m_opt.dampingAlpha));
            m_time += double(n) * m_dt;
            m_sinceGuard += double(n) * m_dt;
            return true;
        }
        rolledBack = !checkSinceGuard();
        if (m_guardEveryCall > 0) --m_guardEveryCall;
    }
    const std::string rollback = rolledBack ? m_status : std::string();
    double remaining = seconds;
    while (remaining > 1e-12) {
        // The state a refused batch returns to stays where the state lives (a GPU: on the device).
        m_backend->saveSnapshot(Snapshot::Before);
        // A sound guard's pass over this very state serves its first batch.
        const GuardSums sc = m_guardScan ? *m_guardScan : guardOf(-1, false, dynamicScaling());
        m_guardScan.reset();
        // Keep the chosen step while it stays below 90 % of the current critical step; else
        // sub-step at `safety` × the current one (and grow back as the tissue relaxes).
        m_dt = m_dtBase <= 0.9f * sc.criticalStep ? m_dtBase : m_opt.safety * sc.criticalStep;
        if (!m_opt.adaptiveStep) m_dt = m_dtBase;
        if (dynamicScaling()) {
            rescaleMasses();
            m_dt = m_dtBase;
        }
        const int n = std::max(1, std::min(m_rescanEvery, int(std::ceil(remaining / m_dt - 1e-6))));
        bool ok = tryStep(n);
        if (!ok && (m_opt.adaptiveStep || m_opt.halveOnBlowUp)) {
            const std::string first = m_status;
            const float dt0 = m_dt;
            for (int h = 1; h <= m_opt.maxHalvings && !ok; ++h) {
                m_dt = dt0 / float(1 << h);
                ok = tryStep(n << h);
            }
            if (!ok) {
                m_dt = dt0;
                m_status = "gave up after halving the time step " + std::to_string(m_opt.maxHalvings) + " times: " + first;
                return false;
            }
            m_status = "ok (time step halved to " + std::to_string(m_dt) + " s after: " + first + ")";
            remaining -= double(dt0) * n;
            continue;
        }
        if (!ok) return false;
        remaining -= double(m_dt) * n;
    }
    if (rolledBack) m_status = "ok (" + rollback + ")";
    return true;
}

bool TledSolver::betweenGuards(double seconds) const {
    return m_opt.guardIntervalS > 0 && m_haveCheckpoint && seconds > 1e-12 && m_guardEveryCall == 0 &&
           m_sinceGuard + seconds < m_opt.guardIntervalS - 1e-12;
}

void TledSolver::setContactSurface(const ContactSurface& s) {
    const std::size_t N = m_model.restPositions.size(), S = s.node.size();
    if (s.restMm.size() != S || s.fixed.size() != S)
        throw Error("FEM contact surface: " + std::to_string(S) + " nodes but " + std::to_string(s.restMm.size()) + " rest positions and " +
                    std::to_string(s.fixed.size()) + " fixed flags");
    for (int n : s.node)
        if (n < 0 || std::size_t(n) >= N)
            throw Error("FEM contact surface: node " + std::to_string(n) + " is not in the mesh (" + std::to_string(N) + " nodes)");
    for (const glm::ivec3& t : s.tris)
        for (int k = 0; k < 3; ++k)
            if (t[k] < 0 || std::size_t(t[k]) >= S)
                throw Error("FEM contact surface: a triangle names surface node " + std::to_string(t[k]) + " of " + std::to_string(S));
    m_backend->setContactSurface(s);
    m_haveContactSurface = true;
}

bool TledSolver::advanceWithContact(double seconds, const ContactTool& tool, ContactResult& out) {
    if (!m_haveContactSurface) throw Error("FEM: advanceWithContact() before setContactSurface()");
    if (betweenGuards(seconds)) {
        // Contact, steps and read-back in one go (a GPU: one graph launch, one small copy back).
        pushBoundary();
        const int n = std::max(1, int(std::ceil(seconds / m_dt - 1e-6)));
        m_backend->contactBatch(&tool, n, stepCoefficients(m_dt, m_opt.dampingAlpha), true);
        m_time += double(n) * m_dt;
        m_sinceGuard += double(n) * m_dt;
        out = m_opt.contactResultOneBatchLate ? m_backend->contactResultBefore() : m_backend->contactResult();
        return true;
    }
    // A guard is due: the contact first, then advance()'s guarded path, then the read-back.
    m_backend->contactBatch(&tool, 0, StepCoefficients{}, false);
    const bool ok = advance(seconds);
    m_backend->contactBatch(nullptr, 0, StepCoefficients{}, true);
    out = m_backend->contactResult();
    return ok;
}

double TledSolver::allowedEnergyOf(const GuardSums& probed) {
    // What the boundary conditions may legitimately put in: the energy of a state with the
    // constrained nodes moved to their targets (`probed`), plus a bound on the external forces'
    // work (each force pushing its node across the whole body).
    if (m_externalDirty) {
        m_externalSum = 0;
        for (const glm::vec3& f : m_external) m_externalSum += double(glm::length(f));
        m_externalDirty = false;
    }
    return std::max(m_energyScale, probed.kinetic + probed.strain + m_externalSum * m_bodyDiagonal);
}

std::pair<GuardSums, GuardSums> TledSolver::guardPairOf(const GuardQuery& a, const GuardQuery& b) {
    pushBoundary(); // the guards read the backend's flags and targets
    GuardQuery qa = a, qb = b;
    qa.dt = qb.dt = double(m_dt);
    std::pair<GuardSums, GuardSums> r;
    m_backend->guardPair(qa, qb, r.first, r.second);
    return r;
}

bool TledSolver::checkSinceGuard() {
    if (m_sinceGuard <= 0) return true;
    ++m_guards;
    // The state now and the last guarded one with its targets probed: two passes, one read-back.
    GuardQuery qNow, qCheck;
    qNow.keepElementSteps = dynamicScaling();
    qCheck.source = int(Snapshot::Checkpoint);
    qCheck.probeTargets = true;
    const auto [now, checkpointProbe] = guardPairOf(qNow, qCheck);
    const bool finite = now.nonFinite == 0;
    const double allowed = allowedEnergyOf(checkpointProbe);
    const double e = finite ? now.kinetic + now.strain : std::numeric_limits<double>::infinity();
    // Between guards nothing re-estimated the step: elements that inverted since are a sign of
    // a step too large for the tissue as it is now, before the energy shows it.
    const int inverted = finite ? now.inverted : 0;
    // And the step the batches took must still be stable for the tissue as it is now (with the
    // masses they ran with): compressed further since the guard, it may no longer be.
    const float stable = finite ? now.scaledStep : std::numeric_limits<float>::max();
    const bool flung = finite && flungApart(now);
    if (finite && std::isfinite(e) && e <= m_opt.energyGrowthLimit * allowed && inverted <= m_checkpointInverted && !flung) {
        // Sound, but with less than a quarter of the step's margin left: guard every batch for a
        // while (each re-estimates the step) instead of rolling the tissue back.
        if (stable < 1.25f * m_dt) {
            m_guardEveryCall = std::max(m_guardEveryCall, 10);
            ++m_guardTightenings;
        }
        m_guardScan = now; // the batch that follows starts from this state
        return true;
    }
    std::ostringstream s;
    s << "rolled back " << m_sinceGuard * 1e3 << " ms to the last guarded state: ";
    if (!finite) s << "non-finite positions";
    else if (flung) s << "a node moved " << std::sqrt(now.maxDisplacement2) * 1e3 << " mm, more than " << kFlungDiagonals << " times as far as the body is long";
    else if (inverted > m_checkpointInverted) s << inverted << " elements inverted (" << m_checkpointInverted << " before)";
    else s << "energy grew to " << e << " J, more than " << m_opt.energyGrowthLimit << " x " << allowed << " J";
    m_backend->restoreSnapshot(Snapshot::Checkpoint);
    m_status = s.str();
    m_sinceGuard = 0;
    ++m_guardRollbacks;
    m_guardEveryCall = 50; // careful for a while
    return false;
}

bool TledSolver::tryStep(int steps) {
    pushBoundary();
    m_backend->step(steps, stepCoefficients(m_dt, m_opt.dampingAlpha));
    // What the batch may put in (the state before it, saved, with the targets probed) and what it
    // did: two passes after the steps, one read-back (the boundary is the one the steps used).
    GuardQuery qBefore, qAfter;
    qBefore.source = int(Snapshot::Before);
    qBefore.probeTargets = true;
    const auto [beforeProbe, after] = guardPairOf(qBefore, qAfter);
    const double allowed = allowedEnergyOf(beforeProbe);
    const bool finite = after.nonFinite == 0;
    const double e = finite ? after.kinetic + after.strain : std::numeric_limits<double>::infinity();
    const bool flung = flungApart(after);
    if (!finite || !std::isfinite(e) || e > m_opt.energyGrowthLimit * allowed || flung) {
        m_backend->restoreSnapshot(Snapshot::Before);
        std::ostringstream s;
        s << "FEM step refused: ";
        if (!finite) s << "non-finite positions after " << steps << " steps";
        else if (flung) s << "a node moved " << std::sqrt(after.maxDisplacement2) * 1e3 << " mm, more than " << kFlungDiagonals << " times as far as the body is long (" << m_bodyDiagonal * 1e3 << " mm)";
        else s << "energy grew to " << e << " J, more than " << m_opt.energyGrowthLimit << " x " << allowed << " J";
        s << " (time step " << m_dt << " s, critical at rest " << m_model.criticalTimeStep << " s); state rolled back";
        m_status = s.str();
        return false;
    }
    m_energyScale = std::max(m_energyScale, e);
    m_time += double(steps) * m_dt;
    m_status = "ok";
    if (m_opt.guardIntervalS > 0) {
        m_checkpointInverted = after.inverted;
        m_backend->saveSnapshot(Snapshot::Checkpoint);
        m_haveCheckpoint = true;
        m_sinceGuard = 0;
    }
    return true;
}

std::vector<glm::vec3> TledSolver::positionsMm() {
    FemState s;
    m_backend->getState(s);
    std::vector<glm::vec3> p(s.u.size());
    for (std::size_t i = 0; i < s.u.size(); ++i) p[i] = glm::vec3((glm::dvec3(m_model.restPositions[i]) + s.u[i]) * 1e3);
    return p;
}

std::vector<glm::vec3> TledSolver::displacementsMm() {
    std::vector<glm::dvec3> u;
    m_backend->getDisplacements(u);
    std::vector<glm::vec3> d(u.size());
    for (std::size_t i = 0; i < u.size(); ++i) d[i] = glm::vec3(u[i] * 1e3);
    return d;
}

std::vector<glm::vec3> TledSolver::velocities() {
    FemState s;
    m_backend->getState(s);
    std::vector<glm::vec3> v(s.u.size());
    for (std::size_t i = 0; i < v.size(); ++i)
        v[i] = glm::vec3(m_opt.integrator == Integrator::SemiImplicitEuler ? s.aux[i] : (s.u[i] - s.aux[i]) / double(m_dt));
    return v;
}

std::vector<glm::mat3> TledSolver::deformationGradients() {
    FemState s;
    m_backend->getState(s);
    std::vector<glm::mat3> F(m_model.tets.size());
    for (std::size_t e = 0; e < F.size(); ++e) {
        const glm::ivec4 t = m_model.tets[e];
        F[e] = glm::mat3(1.0f) + displacementGradient(s.u[std::size_t(t.x)], s.u[std::size_t(t.y)], s.u[std::size_t(t.z)], s.u[std::size_t(t.w)],
                                   m_model.DmInv[e]);
    }
    return F;
}

template <class Disp> glm::dvec3 TledSolver::reactionOf(const std::vector<int>& nodes, const Disp& u) const {
    const std::size_t N = m_model.restPositions.size();
    std::vector<char> held(N, 0);
    std::vector<int> elems;
    elems.reserve(nodes.size() * 24);
    for (int n : nodes) {
        if (n < 0 || std::size_t(n) >= N)
            throw Error("FEM reaction force: node " + std::to_string(n) + " is not in the mesh (" + std::to_string(N) + " nodes)");
        held[std::size_t(n)] = 1;
        for (int k = m_model.incidenceOffset[std::size_t(n)]; k < m_model.incidenceOffset[std::size_t(n) + 1]; ++k)
            elems.push_back(m_model.incidence[std::size_t(k)] / 4);
    }
    std::sort(elems.begin(), elems.end());
    elems.erase(std::unique(elems.begin(), elems.end()), elems.end());
    glm::dvec3 sum(0.0);
    for (int ei : elems) {
        const auto e = std::size_t(ei);
        const glm::ivec4 t = m_model.tets[e];
        const ElementForces f = elementForces(u(std::size_t(t.x)), u(std::size_t(t.y)), u(std::size_t(t.z)), u(std::size_t(t.w)),
                                              m_model.DmInv[e], m_model.volume[e], m_model.lame[e], m_opt.stress);
        for (int a = 0; a < 4; ++a)
            if (held[std::size_t(t[a])]) sum += glm::dvec3(f.f[a]);
    }
    return sum;
}

glm::vec3 TledSolver::reactionForce(const std::vector<int>& nodes) {
    FemState s;
    m_backend->getState(s);
    return glm::vec3(reactionOf(nodes, [&](std::size_t i) { return s.u[i]; }));
}

glm::vec3 TledSolver::reactionForce(const std::vector<int>& nodes, const std::vector<glm::vec3>& displacementsMm) const {
    if (displacementsMm.size() != m_model.restPositions.size())
        throw Error("FEM reaction force: " + std::to_string(displacementsMm.size()) + " displacements for " +
                    std::to_string(m_model.restPositions.size()) + " nodes");
    return glm::vec3(reactionOf(nodes, [&](std::size_t i) { return glm::dvec3(displacementsMm[i]) * 1e-3; }));
}

glm::dvec3 TledSolver::batchReaction(const std::vector<int>& nodes, double& maxDisplacementMm) {
    const std::size_t N = m_model.restPositions.size();
    for (int n : nodes)
        if (n < 0 || std::size_t(n) >= N)
            throw Error("FEM reaction force: node " + std::to_string(n) + " is not in the mesh (" + std::to_string(N) + " nodes)");
    double maxM = 0;
    const glm::dvec3 f = m_backend->reactionForce(nodes, &maxM);
    maxDisplacementMm = maxM * 1e3;
    return f;
}

void TledSolver::displacementsMm(const std::vector<int>& nodes, std::vector<glm::dvec3>& outMm) {
    m_backend->gatherDisplacements(nodes, outMm);
    for (glm::dvec3& d : outMm) d *= 1e3;
}

std::vector<float> TledSolver::massesInUse() {
    std::vector<float> m;
    m_backend->getMasses(m);
    return m;
}

EnergyReport TledSolver::energy() {
    const GuardSums g = guardOf(-1, false, false);
    EnergyReport r;
    r.kinetic = g.kinetic;
    r.strain = g.strain;
    return r;
}

std::pair<float, int> TledSolver::inversionReport() {
    const auto F = deformationGradients();
    float minJ = std::numeric_limits<float>::max();
    int inverted = 0;
    for (const glm::mat3& f : F) {
        const float J = glm::determinant(f);
        minJ = std::min(minJ, J);
        inverted += J <= 0 ? 1 : 0;
    }
    return {minJ, inverted};
}

#ifndef TREPHINE_HAVE_CUDA
std::unique_ptr<FemBackend> makeCudaBackend() { return nullptr; }
bool cudaBackendAvailable() { return false; }
std::string cudaDeviceName() { return "none (built without CUDA)"; }
#endif

} // namespace trephine::fem
