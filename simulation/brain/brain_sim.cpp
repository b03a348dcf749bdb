// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/brain/brain_sim.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "simulation/common/error.h"

namespace trephine::brainsim {

namespace {
/// `brain` itself when it has its boundary faces, else a copy in `scratch` with them.
const TetMesh& withTopology(const TetMesh& brain, TetMesh& scratch) {
    if (!brain.boundaryFaces.empty()) return brain;
    scratch.positions = brain.positions;
    scratch.tets = brain.tets;
    scratch.buildTopology();
    return scratch;
}
} // namespace

std::vector<char> skullBaseVertices(const TetMesh& brain, double fraction) {
    std::vector<char> held(brain.vertexCount(), 0);
    if (fraction <= 0 || brain.positions.empty()) return held;
    float zlo = 3e38f, zhi = -3e38f;
    for (const glm::vec3& p : brain.positions) zlo = std::min(zlo, p.z), zhi = std::max(zhi, p.z);
    const float limit = zlo + float(fraction) * (zhi - zlo);
    TetMesh scratch;
    const TetMesh* m = &withTopology(brain, scratch);
    for (const BoundaryFace& f : m->boundaryFaces)
        for (int k = 0; k < 3; ++k) {
            const int v = m->tets[std::size_t(f.tet)][kTetFaces[f.face][k]];
            if (brain.positions[std::size_t(v)].z <= limit) held[std::size_t(v)] = 1;
        }
    return held;
}

Region makeRegion(const TetMesh& brain, const glm::dvec3& centre, double radiusMm, const std::vector<char>& heldVertices) {
    Region r;
    const std::size_t T = brain.tetCount(), V = brain.vertexCount();
    if (heldVertices.size() != V) throw Error("brain region: the held-vertex list does not match the mesh");
    std::vector<char> in(T, 0);
    for (std::size_t t = 0; t < T; ++t) {
        const glm::ivec4 q = brain.tets[t];
        const glm::dvec3 c = (glm::dvec3(brain.positions[std::size_t(q.x)]) + glm::dvec3(brain.positions[std::size_t(q.y)]) +
                              glm::dvec3(brain.positions[std::size_t(q.z)]) + glm::dvec3(brain.positions[std::size_t(q.w)])) /
                             4.0;
        in[t] = radiusMm <= 0 || glm::length(c - centre) <= radiusMm;
    }
    // Region vertices numbered in the brain's vertex order: the whole brain keeps its numbering,
    // so a renderer can read the FEM's displacements as the mesh's (zero-copy on a GPU).
    std::vector<int> toSub(V, -1);
    std::vector<char> touchesStill(V, 0), used(V, 0);
    for (std::size_t t = 0; t < T; ++t) {
        const glm::ivec4 q = brain.tets[t];
        for (int k = 0; k < 4; ++k) (in[t] ? used : touchesStill)[std::size_t(q[k])] = 1;
        if (in[t]) r.elements.push_back(int(t));
    }
    for (std::size_t v = 0; v < V; ++v)
        if (used[v]) {
            toSub[v] = int(r.toFull.size());
            r.toFull.push_back(int(v));
        }
    if (r.elements.empty())
        throw Error("brain region: no element of the brain lies within " + std::to_string(radiusMm) + " mm of the opening");
    r.mesh.positions.reserve(r.toFull.size());
    for (int v : r.toFull) {
        r.mesh.positions.push_back(brain.positions[std::size_t(v)]);
        if (!brain.volumeCoords.empty()) r.mesh.volumeCoords.push_back(brain.volumeCoords[std::size_t(v)]);
        if (touchesStill[std::size_t(v)] || heldVertices[std::size_t(v)]) r.fixed.push_back(int(r.mesh.positions.size()) - 1);
    }
    for (int t : r.elements) {
        const glm::ivec4 q = brain.tets[std::size_t(t)];
        r.mesh.tets.push_back({toSub[std::size_t(q.x)], toSub[std::size_t(q.y)], toSub[std::size_t(q.z)], toSub[std::size_t(q.w)]});
        if (!brain.labels.empty()) r.mesh.labels.push_back(brain.labels[std::size_t(t)]);
    }
    // The brain's outer surface (not the cut faces of the region, which touch the still brain).
    TetMesh scratch;
    const TetMesh* m = &withTopology(brain, scratch);
    for (const BoundaryFace& f : m->boundaryFaces) {
        if (!in[std::size_t(f.tet)]) continue;
        const glm::ivec4 q = brain.tets[std::size_t(f.tet)];
        r.surface.push_back({toSub[std::size_t(q[kTetFaces[f.face][0]])], toSub[std::size_t(q[kTetFaces[f.face][1]])],
                             toSub[std::size_t(q[kTetFaces[f.face][2]])]});
    }
    return r;
}

glm::dvec3 closestPointOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
    // Ericson, Real-Time Collision Detection, 5.1.5: Voronoi regions of the vertices and edges.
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

BrainSimulator::BrainSimulator(const TetMesh& brain, const glm::dvec3& openingCentre, const BrainParams& params,
                               std::unique_ptr<fem::FemBackend> backend)
    : m_p(params), m_rest(brain.positions), m_brainTets(brain.tetCount()) {
    if (!(params.batchS > 0) || !std::isfinite(params.batchS)) throw Error("brain: the FEM batch must be a positive time");
    TetMesh scratch; // the brain's topology, built once for both uses
    const TetMesh& b = withTopology(brain, scratch);
    m_region = makeRegion(b, openingCentre, params.regionRadiusMm, skullBaseVertices(b, params.baseFraction));
    m_wholeNumbering = m_region.sharesBrainNumbering(brain.vertexCount());
    fem::FemOptions o;
    o.stress.model = fem::MaterialModel::NeoHookean;
    o.dampingAlpha = params.dampingAlpha;
    o.massScaledStep = float(params.massScaledStepS);
    o.threads = params.threads;
    o.guardIntervalS = params.guardIntervalS;
    // Under a tool the compressed elements beside it would shrink the whole brain's step 25-fold
    // (0.2 ms to 8 µs at a 6 mm push on the default brain); they get heavier instead.
    o.dynamicMassScaling = params.massScaledStepS > 0;
    if (!backend && params.preferGpu) backend = fem::makeCudaBackend();
    const bool gpu = backend && std::string(backend->name()) != "cpu";
    o.assembly = gpu ? fem::Assembly::SlicedEll : fem::Assembly::Gather; // the fastest of each (bench/results/fem_h100.txt)
    m_solver = std::make_unique<fem::TledSolver>(m_region.mesh, std::vector<fem::Tissue>{params.tissue}, o, std::move(backend));
    m_solver->fixNodes(m_region.fixed);
    const std::size_t N = m_region.mesh.vertexCount();
    m_isFixed.assign(N, 0);
    for (int v : m_region.fixed) m_isFixed[std::size_t(v)] = 1;
    m_held.assign(N, 0);
    // Contact reads only the outer surface's nodes: numbered 0..S-1 here, gathered once a batch.
    std::vector<int> slot(N, -1);
    for (const glm::ivec3& f : m_region.surface)
        for (int k = 0; k < 3; ++k)
            if (slot[std::size_t(f[k])] < 0) {
                slot[std::size_t(f[k])] = int(m_surfaceNodes.size());
                m_surfaceNodes.push_back(f[k]);
            }
    m_surfaceTris.reserve(m_region.surface.size());
    for (const glm::ivec3& f : m_region.surface)
        m_surfaceTris.push_back({slot[std::size_t(f.x)], slot[std::size_t(f.y)], slot[std::size_t(f.z)]});
    m_surfaceDisp.assign(m_surfaceNodes.size(), glm::dvec3(0.0));
}

BrainSimulator::~BrainSimulator() = default;

void BrainSimulator::updateContact() {
    // The surface nodes' positions after the last batch (gathered once per batch, in advance()).
    const std::size_t S = m_surfaceNodes.size();
    std::vector<glm::dvec3> p(S);
    for (std::size_t i = 0; i < S; ++i) p[i] = glm::dvec3(m_region.mesh.positions[std::size_t(m_surfaceNodes[i])]) + m_surfaceDisp[i];
    std::vector<int> newHeld;
    if (m_tool.present && m_tool.radius > 0) {
        const glm::dvec3 c = m_tool.centre;
        const double r = m_tool.radius, keep = r + m_p.releaseMm;
        // Triangles near the tool (a bound that covers the pushes below).
        std::vector<int> near;
        for (std::size_t t = 0; t < m_surfaceTris.size(); ++t) {
            const glm::ivec3 f = m_surfaceTris[t];
            const glm::dvec3 lo = glm::min(glm::min(p[std::size_t(f.x)], p[std::size_t(f.y)]), p[std::size_t(f.z)]);
            const glm::dvec3 hi = glm::max(glm::max(p[std::size_t(f.x)], p[std::size_t(f.y)]), p[std::size_t(f.z)]);
            const glm::dvec3 d = glm::max(glm::max(lo - c, c - hi), glm::dvec3(0.0));
            if (glm::length(d) <= keep + 1.0) near.push_back(int(t));
        }
        std::vector<char> pushed(S, 0), close(S, 0);
        std::vector<glm::dvec3> from(p);
        // Push the penetrating triangles' free nodes out to the sphere; a few rounds settle
        // nodes shared by several triangles (each round moves a node by its largest request).
        for (int round = 0; round < 4; ++round) {
            std::vector<glm::dvec3> req(S, glm::dvec3(0.0));
            bool any = false;
            for (int t : near) {
                const glm::ivec3 f = m_surfaceTris[std::size_t(t)];
                const glm::dvec3 a = p[std::size_t(f.x)], b = p[std::size_t(f.y)], cc = p[std::size_t(f.z)];
                const glm::dvec3 q = closestPointOnTriangle(c, a, b, cc);
                const double d = glm::length(q - c);
                if (d < keep)
                    for (int k = 0; k < 3; ++k) close[std::size_t(f[k])] = 1;
                if (d >= r - 1e-9) continue;
                // Centre outside the triangle's plane: push its closest point radially out to the
                // sphere. At or past the surface (the tool sunk in deeper than its radius, or
                // exactly on it): push inward, to the sphere's far side.
                glm::dvec3 nOut = glm::cross(b - a, cc - a);
                nOut = glm::length(nOut) > 0 ? glm::normalize(nOut) : glm::dvec3(0, 0, 1);
                const double h = glm::dot(c - q, nOut);
                const glm::dvec3 push = h > 1e-6 ? (q - c) / d * (r - d) : -nOut * (r - h);
                for (int k = 0; k < 3; ++k) {
                    const auto v = std::size_t(f[k]);
                    if (m_isFixed[std::size_t(m_surfaceNodes[v])]) continue;
                    if (glm::dot(push, push) > glm::dot(req[v], req[v])) req[v] = push;
                    any = true;
                }
            }
            if (!any) break;
            for (std::size_t v = 0; v < S; ++v)
                if (req[v] != glm::dvec3(0.0)) {
                    p[v] += req[v];
                    pushed[v] = 1;
                }
        }
        // The tissue follows at most `maxNodeSpeed`: a tool that jumps in (a fast mouse) dents
        // it over a few batches instead of in one explicit step (which would need a far smaller
        // time step); the tool is ahead of the surface meanwhile.
        const double maxMove = m_p.maxNodeSpeedMmPerS * m_p.batchS;
        for (std::size_t v = 0; v < S; ++v) {
            const int node = m_surfaceNodes[v];
            if (m_isFixed[std::size_t(node)]) continue;
            if (pushed[v] || (m_held[std::size_t(node)] && close[v])) {
                glm::dvec3 move = p[v] - from[v];
                const double len = glm::length(move);
                if (len > maxMove) move *= maxMove / len;
                m_solver->prescribe(node, glm::vec3(from[v] + move));
                newHeld.push_back(node);
            }
        }
    }
    std::vector<char> nowHeld(m_held.size(), 0);
    for (int v : newHeld) nowHeld[std::size_t(v)] = 1;
    for (int v : m_heldList)
        if (!nowHeld[std::size_t(v)]) m_solver->release(v);
    m_held.swap(nowHeld);
    m_heldList.swap(newHeld);
}

bool BrainSimulator::advance(double seconds) {
    if (!m_status.ok) return false;
    updateContact();
    if (!m_solver->advance(seconds)) {
        m_status.ok = false;
        m_status.force = glm::dvec3(0.0);
        m_failure = "the brain's FEM failed: " + m_solver->status();
        return false;
    }
    m_status.simTime = m_solver->simulatedTime();
    m_status.tool = m_tool;
    m_status.heldNodes = int(m_heldList.size());
    // A batch's read-back, computed where the state lives: the force on the held nodes and the
    // largest displacement (sums), and the surface nodes that the next contact looks at.
    double maxMm = 0;
    m_status.force = m_solver->batchReaction(m_heldList, maxMm);
    m_solver->displacementsMm(m_surfaceNodes, m_surfaceDisp);
    m_status.maxDisplacementMm = maxMm;
    m_status.steps = std::llround(m_solver->simulatedTime() / std::max(1e-12, double(m_solver->timeStep())));
    ++m_status.batches;
    return true;
}

void BrainSimulator::positions(std::vector<glm::vec3>& out) const {
    out = m_rest;
    const std::vector<glm::vec3> disp = m_solver->displacementsMm(); // the whole region: a renderer's read-back
    for (std::size_t i = 0; i < m_region.toFull.size(); ++i)
        out[std::size_t(m_region.toFull[i])] = m_region.mesh.positions[i] + disp[i];
}

std::vector<glm::vec3> BrainSimulator::regionDisplacements() const { return m_solver->displacementsMm(); }

bool Region::sharesBrainNumbering(std::size_t brainVertices) const {
    if (toFull.size() != brainVertices) return false;
    for (std::size_t i = 0; i < toFull.size(); ++i)
        if (toFull[i] != int(i)) return false;
    return true;
}

BrainSimulator::DisplacementView BrainSimulator::displacementBuffer() const {
    if (!m_wholeNumbering) return {};
    return {m_solver->displacementBuffer(), m_solver->backend().displacementBufferOnDevice()};
}

void LocalContactModel::update(const BrainStatus& s) {
    const double f1 = glm::length(s.force);
    if (m_have && f1 > 1e-6 && glm::length(m_last.force) > 1e-6) {
        const glm::dvec3 n = s.force / f1;
        const double dd = glm::dot(s.tool.centre - m_last.tool.centre, -n); // deeper: positive
        const double dF = glm::dot(s.force - m_last.force, n);
        if (std::abs(dd) > 0.02) {
            const double k = dF / dd;
            if (k > 0 && std::isfinite(k)) m_k = std::clamp(0.7 * m_k + 0.3 * k, 0.002, 0.5);
        }
    }
    m_last = s;
    m_have = true;
}

glm::dvec3 LocalContactModel::force(const ToolSphere& now) const {
    if (!m_have || !now.present) return glm::dvec3(0.0);
    const double f0 = glm::length(m_last.force);
    if (!(f0 > 1e-9)) return glm::dvec3(0.0);
    const glm::dvec3 n = m_last.force / f0;
    const double dd = glm::dot(now.centre - m_last.tool.centre, -n);
    const double along = std::max(0.0, f0 + m_k * dd); // the tissue pushes, never pulls
    return m_last.force + (along - f0) * n;
}

void accumulate(drill::BrainTouchStats& st, double& apartS, const BrainStatus& s, const glm::dvec3& force, double dt) {
    const bool now = s.heldNodes > 0 || glm::length(force) > 1e-6;
    if (now) st.contactS += dt;
    // A new touch after 0.1 s apart (a surface grazed at its first node flickers in and out).
    if (now && apartS > 0.1) ++st.contacts;
    apartS = now ? 0.0 : apartS + dt;
    st.peakForceN = std::max(st.peakForceN, glm::length(force));
    st.maxDisplacementMm = std::max(st.maxDisplacementMm, s.maxDisplacementMm);
    st.femSteps = s.steps;
}

glm::dvec3 BrainSync::toolForce(const glm::dvec3& centre, double radius, double dt) {
    const ToolSphere tool{centre, radius, true};
    m_pending += dt;
    if (m_pending >= m_sim->params().batchS - 1e-12) {
        m_sim->setTool(tool);
        m_sim->advance(m_pending);
        m_model.update(m_sim->status());
        m_pending = 0;
    }
    const glm::dvec3 f = m_sim->status().ok ? m_model.force(tool) : glm::dvec3(0.0);
    m_stats.dynamicElements = m_sim->dynamicElements();
    m_stats.brainElements = m_sim->brainElements();
    accumulate(m_stats, m_apart, m_sim->status(), f, dt);
    return f;
}

BrainThread::BrainThread(std::unique_ptr<BrainSimulator> sim) : m_sim(std::move(sim)) {
    m_stats.dynamicElements = m_statsCopy.dynamicElements = m_sim->dynamicElements();
    m_stats.brainElements = m_statsCopy.brainElements = m_sim->brainElements();
}

BrainThread::~BrainThread() { stop(); }

void BrainThread::start() {
    if (m_running.exchange(true)) return;
    m_stop.store(false);
    m_thread = std::thread([this] { run(); });
}

void BrainThread::stop() {
    m_stop.store(true);
    if (m_thread.joinable()) m_thread.join();
    m_running.store(false);
}

void BrainThread::run() {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto lastPositions = t0, lastRate = t0;
    double simTime = 0, simAtRate = 0;
    const double batch = m_sim->params().batchS;
    while (!m_stop.load(std::memory_order_relaxed)) {
        ToolSphere tool;
        if (m_toolIn.read(tool)) m_sim->setTool(tool);
        const auto now = clock::now();
        const double wall = std::chrono::duration<double>(now - t0).count();
        if (simTime > wall) { // ahead of real time: wait (the tool may move meanwhile)
            std::this_thread::sleep_for(std::chrono::microseconds(200));
            continue;
        }
        if (!m_sim->advance(batch)) {
            {
                std::lock_guard<std::mutex> lock(m_faultMutex);
                m_fault = m_sim->failure();
            }
            m_failed.store(true);
            m_statusOut.write(m_sim->status());
            break;
        }
        // Behind real time: the FEM runs slower than the clock (reported); it does not try to
        // catch up more than 50 ms, which would only make the tissue jump.
        simTime = std::max(simTime + batch, wall - 0.05);
        m_statusOut.write(m_sim->status());
        m_steps.store(m_sim->status().steps);
        m_simTime.store(m_sim->status().simTime);
        m_guards.store(m_sim->solver().guards());
        m_rollbacks.store(m_sim->solver().guardRollbacks());
        m_tightenings.store(m_sim->solver().guardTightenings());
        const auto after = clock::now();
        if (m_publishPositions.load(std::memory_order_relaxed) && after - lastPositions > std::chrono::milliseconds(15)) {
            std::vector<glm::vec3> pos;
            m_sim->positions(pos);
            std::lock_guard<std::mutex> lock(m_posMutex);
            m_positions.swap(pos);
            m_positionsFresh = true;
            lastPositions = after;
        }
        const double since = std::chrono::duration<double>(after - lastRate).count();
        if (since >= 1.0) {
            m_rtf.store((m_sim->status().simTime - simAtRate) / since);
            simAtRate = m_sim->status().simTime;
            lastRate = after;
        }
    }
    m_running.store(false);
}

glm::dvec3 BrainThread::toolForce(const glm::dvec3& centre, double radius, double dt) {
    const ToolSphere tool{centre, radius, true};
    m_toolIn.write(tool);
    BrainStatus s;
    if (m_statusOut.read(s)) {
        m_model.update(s);
        m_last = s;
    }
    const glm::dvec3 f = m_failed.load() ? glm::dvec3(0.0) : m_model.force(tool);
    accumulate(m_stats, m_apart, m_last, f, dt);
    if (++m_ticks % 16 == 0) { // hand the statistics over without ever waiting for the lock
        std::unique_lock<std::mutex> lock(m_statsMutex, std::try_to_lock);
        if (lock.owns_lock()) m_statsCopy = m_stats;
    }
    return f;
}

drill::BrainTouchStats BrainThread::stats() const {
    std::lock_guard<std::mutex> lock(m_statsMutex);
    return m_statsCopy;
}

std::string BrainThread::failure() const {
    std::lock_guard<std::mutex> lock(m_faultMutex);
    return m_fault;
}

bool BrainThread::latestPositions(std::vector<glm::vec3>& out) {
    std::lock_guard<std::mutex> lock(m_posMutex);
    if (!m_positionsFresh) return false;
    out = m_positions;
    m_positionsFresh = false;
    return true;
}

} // namespace trephine::brainsim
