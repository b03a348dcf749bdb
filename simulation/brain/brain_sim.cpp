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

fem::FemOptions femOptionsFor(const BrainParams& params, bool gpu) {
    fem::FemOptions o;
    o.stress.model = fem::MaterialModel::NeoHookean;
    o.dampingAlpha = params.dampingAlpha;
    o.massScaledStep = float(params.massScaledStepS);
    o.threads = params.threads;
    o.guardIntervalS = params.guardIntervalS;
    // Under a tool the compressed elements beside it would shrink the whole brain's step 25-fold
    // (0.2 ms to 8 µs at a 6 mm push on the default brain); they get heavier instead.
    o.dynamicMassScaling = params.massScaledStepS > 0;
    o.assembly = gpu ? params.gpuAssembly : fem::Assembly::Gather;
    o.contactResultOneBatchLate = gpu && params.forceOneBatchLate;
    return o;
}

BrainSimulator::BrainSimulator(const TetMesh& brain, const glm::dvec3& openingCentre, const BrainParams& params,
                               std::unique_ptr<fem::FemBackend> backend)
    : m_p(params), m_rest(brain.positions), m_brainTets(brain.tetCount()) {
    if (!(params.batchS > 0) || !std::isfinite(params.batchS)) throw Error("brain: the FEM batch must be a positive time");
    TetMesh scratch; // the brain's topology, built once for both uses
    const TetMesh& b = withTopology(brain, scratch);
    m_region = makeRegion(b, openingCentre, params.regionRadiusMm, skullBaseVertices(b, params.baseFraction));
    m_wholeNumbering = m_region.sharesBrainNumbering(brain.vertexCount());
    if (!backend && params.preferGpu) backend = fem::makeCudaBackend();
    const bool gpu = backend && std::string(backend->name()) != "cpu";
    const fem::FemOptions o = femOptionsFor(params, gpu);
    m_solver = std::make_unique<fem::TledSolver>(m_region.mesh, std::vector<fem::Tissue>{params.tissue}, o, std::move(backend));
    m_solver->fixNodes(m_region.fixed);
    const std::size_t N = m_region.mesh.vertexCount();
    m_isFixed.assign(N, 0);
    for (int v : m_region.fixed) m_isFixed[std::size_t(v)] = 1;
    // Contact looks only at the outer surface's nodes, numbered 0..S-1 here (the contact's slots).
    std::vector<int> slot(N, -1);
    for (const glm::ivec3& f : m_region.surface)
        for (int k = 0; k < 3; ++k)
            if (slot[std::size_t(f[k])] < 0) {
                slot[std::size_t(f[k])] = int(m_surfaceNodes.size());
                m_surfaceNodes.push_back(f[k]);
            }
    // The contact runs on the FEM's backend (fem/sphere_contact.h): the surface goes there once.
    fem::ContactSurface cs;
    cs.tris.reserve(m_region.surface.size());
    for (const glm::ivec3& f : m_region.surface) cs.tris.push_back({slot[std::size_t(f.x)], slot[std::size_t(f.y)], slot[std::size_t(f.z)]});
    cs.node = m_surfaceNodes;
    for (int v : m_surfaceNodes) {
        cs.restMm.push_back(glm::dvec3(m_region.mesh.positions[std::size_t(v)]));
        cs.fixed.push_back(m_isFixed[std::size_t(v)]);
    }
    m_solver->setContactSurface(cs);
    m_contactSurface = std::move(cs);
}

BrainSimulator::~BrainSimulator() = default;

fem::ContactTool contactToolFor(const ToolSphere& t, const BrainParams& p) {
    fem::ContactTool tool;
    tool.centre = t.centre;
    tool.radius = t.radius;
    tool.present = t.present ? 1 : 0;
    tool.releaseMm = p.releaseMm;
    tool.maxMoveMm = p.maxNodeSpeedMmPerS * p.batchS;
    return tool;
}

bool BrainSimulator::advance(double seconds) {
    if (!m_status.ok) return false;
    // One batch where the state lives: the tool's contact, the FEM, and the read-back (the force
    // on the held nodes, the largest displacement, the held count). A GPU: one graph launch.
    const fem::ContactTool tool = contactToolFor(m_tool, m_p);
    fem::ContactResult r;
    if (!m_solver->advanceWithContact(seconds, tool, r)) {
        m_status.ok = false;
        m_status.force = glm::dvec3(0.0);
        m_failure = "the brain's FEM failed: " + m_solver->status();
        return false;
    }
    m_status.simTime = m_solver->simulatedTime();
    m_status.tool = m_tool;
    m_status.heldNodes = r.heldNodes;
    // A state gone non-finite between guards (the next guard rolls it back) must not reach the
    // hand: the force stays the last sound one meanwhile.
    if (std::isfinite(r.force.x) && std::isfinite(r.force.y) && std::isfinite(r.force.z)) m_status.force = r.force;
    m_status.maxDisplacementMm = r.maxDisplacementMm;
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
