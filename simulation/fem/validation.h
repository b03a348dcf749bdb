// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Validation problems of the FEM with analytic answers, shared by the tests (CPU) and the
/// benchmark (GPU, where fine meshes are cheap).
#include <memory>

#include "simulation/fem/tled.h"

namespace trephine::fem {

struct CantileverResult {
    int elementsThroughThickness = 0;
    std::size_t tets = 0;
    double tipDeflectionMm = 0, eulerBernoulliMm = 0;
    double relativeError() const { return std::abs(tipDeflectionMm - eulerBernoulliMm) / eulerBernoulliMm; }
    /// Out-of-balance force at the end, max over free nodes of |f_elastic + f_external|, relative
    /// to the load per tip node: how far from static equilibrium the relaxation stopped.
    double residual = 0;
    bool ok = false;
};

/// A 100 × 10 × 10 mm beam clamped at x = 0 with a small tip load on its end face (deflection
/// ~0.1 mm, so linear theory holds), solved to rest by dynamic relaxation (critical damping of
/// the first bending mode). `n` elements through the thickness, 10·n along the beam. ν = 0, so
/// Euler–Bernoulli δ = P L³ / (3 E I) applies without a plate correction.
CantileverResult solveCantilever(int n, std::unique_ptr<FemBackend> backend = {}, Assembly assembly = Assembly::Gather,
                                 Integrator integrator = Integrator::CentralDifference, double periods = 2.0);

} // namespace trephine::fem
