// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/fem/validation.h"

#include <cmath>

namespace trephine::fem {

CantileverResult solveCantilever(int n, std::unique_ptr<FemBackend> backend, Assembly assembly, Integrator integrator,
                                 double periods) {
    const float L = 100, h = 10, E = 3000, P = 8e-7f, rho = 1040;
    const double I = double(h) * h * h * h / 12.0 * 1e-12; // m⁴
    CantileverResult r;
    r.elementsThroughThickness = n;
    r.eulerBernoulliMm = P * std::pow(L * 1e-3, 3) / (3 * E * I) * 1e3;
    TetMesh mesh = makeBoxMesh(10 * n, n, n, glm::vec3(L, h, h));
    r.tets = mesh.tetCount();
    FemOptions o;
    o.stress.model = MaterialModel::StVenantKirchhoff;
    o.assembly = assembly;
    o.integrator = integrator;
    const double f1 = 0.5596 * std::sqrt(E * I / (rho * h * h * 1e-6 * std::pow(L * 1e-3, 4))); // Hz
    o.dampingAlpha = float(2 * 2 * M_PI * f1); // critical damping of the first mode
    TledSolver s(mesh, {Tissue{E, 0.0f, rho}}, o, std::move(backend));
    std::vector<int> fixed, tip;
    for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
        if (mesh.positions[i].x < 1e-3f) fixed.push_back(int(i));
        if (mesh.positions[i].x > L - 1e-3f) tip.push_back(int(i));
    }
    s.fixNodes(fixed);
    for (int t : tip) s.setExternalForce(t, {0, 0, -P / float(tip.size())});
    r.ok = s.advance(periods / f1); // two periods: the critically damped first mode decays by e^-12.6
    const auto p = s.positionsMm();
    for (int t : tip) r.tipDeflectionMm += (mesh.positions[std::size_t(t)].z - p[std::size_t(t)].z) / double(tip.size());
    std::vector<glm::vec3> fe;
    s.backend().elasticForces(fe);
    std::vector<char> isFixed(mesh.positions.size(), 0), isTip(mesh.positions.size(), 0);
    for (int f : fixed) isFixed[std::size_t(f)] = 1;
    for (int t : tip) isTip[std::size_t(t)] = 1;
    const double perNode = P / double(tip.size());
    for (std::size_t i = 0; i < fe.size(); ++i) {
        if (isFixed[i]) continue;
        glm::dvec3 f(fe[i]);
        if (isTip[i]) f.z -= perNode;
        r.residual = std::max(r.residual, glm::length(f) / perNode);
    }
    return r;
}

} // namespace trephine::fem
