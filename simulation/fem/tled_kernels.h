// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// TLED (Total Lagrangian Explicit Dynamics) on linear tetrahedra: the per-element and per-node
/// updates, shared verbatim by the CPU backend and the CUDA backend (reference section 5.3.2;
/// Miller et al. 2007; Irving et al. 2004 for inverted elements).
///
/// Units inside the solver: SI (metres, seconds, kilograms, newtons, pascals). The state is the
/// nodal *displacement* u = x − X (m), in double: near equilibrium a step's increment dt²·r/m
/// falls below half an ulp of a float u long before the out-of-balance force r is small (a
/// relaxed float32 cantilever stopped with residuals of 17 % of its nodal load). Stresses and
/// forces stay float: u's differences are taken in double and rounded once. The solver's API
/// converts from and to patient mm.
///
/// Per element, with Dm = [X1−X0, X2−X0, X3−X0] precomputed as Dm⁻¹ and V0 = det(Dm)/6:
///   F = I + [u1−u0, u2−u0, u3−u0] · Dm⁻¹,   P = P(F) (first Piola–Kirchhoff stress),
///   H = −V0 · P · Dm⁻ᵀ,   f1, f2, f3 = columns of H,   f0 = −(f1 + f2 + f3),
/// which is reference Eq. 5.2 (−⅓ P Σ A_i N_i over the faces at node a) written with Dm⁻¹.
/// These are the *elastic* forces on the nodes (minus the internal forces).
#include <cmath>

#include "simulation/core/hd.h"

namespace trephine::fem {

enum class MaterialModel : int { StVenantKirchhoff = 0, NeoHookean = 1 };

/// Lamé parameters (Pa) of one element.
struct Lame {
    float lambda, mu;
};

TREPHINE_HD Lame lameFromYoung(float E, float nu) {
    return {E * nu / ((1.0f + nu) * (1.0f - 2.0f * nu)), E / (2.0f * (1.0f + nu))};
}

/// Settings of the stress evaluation, the same for every element.
struct StressSettings {
    MaterialModel model = MaterialModel::NeoHookean;
    /// Irving et al. 2004: when J = det F falls below `invertJ`, F is diagonalised, its singular
    /// values are clamped to at least `clampSigma` (the smallest may be negative: an inverted
    /// element), and the stress of the clamped diagonal state is rotated back. This keeps a
    /// restoring force through inversion instead of NaN (neo-Hookean) or collapse (StVK).
    /// The clamp is small so that it only acts near inversion: above it both paths give the same
    /// stress, and the switch at `invertJ` is continuous.
    int invertible = 1;
    float invertJ = 0.35f;
    float clampSigma = 0.05f;
};

/// The displacement gradient H = ∂u/∂X = F − I from the four nodal displacements (m). The
/// stresses are evaluated from H, never from F − I: at the small strains of tissue F − I loses
/// most of its digits in float (relative error ~1e-7 / strain).
TREPHINE_HD glm::mat3 displacementGradient(const glm::vec3& u0, const glm::vec3& u1, const glm::vec3& u2,
                                           const glm::vec3& u3, const glm::mat3& DmInv) {
    return glm::mat3(u1 - u0, u2 - u0, u3 - u0) * DmInv;
}

/// The same from double-precision displacements: differences in double, then float.
TREPHINE_HD glm::mat3 displacementGradient(const glm::dvec3& u0, const glm::dvec3& u1, const glm::dvec3& u2,
                                           const glm::dvec3& u3, const glm::mat3& DmInv) {
    return glm::mat3(glm::vec3(u1 - u0), glm::vec3(u2 - u0), glm::vec3(u3 - u0)) * DmInv;
}

/// F from the four nodal displacements (m).
TREPHINE_HD glm::mat3 deformationGradient(const glm::vec3& u0, const glm::vec3& u1, const glm::vec3& u2,
                                          const glm::vec3& u3, const glm::mat3& DmInv) {
    return glm::mat3(1.0f) + displacementGradient(u0, u1, u2, u3, DmInv);
}

/// det(I + H) − 1 without cancellation: tr H + (principal 2×2 minors of H) + det H.
TREPHINE_HD float detMinusOne(const glm::mat3& H) {
    const float tr = H[0][0] + H[1][1] + H[2][2];
    const float m2 = H[0][0] * H[1][1] - H[1][0] * H[0][1] + H[0][0] * H[2][2] - H[2][0] * H[0][2] + H[1][1] * H[2][2] -
                     H[2][1] * H[1][2];
    return tr + m2 + glm::determinant(H);
}

/// Principal stresses of a diagonal state σ (first Piola–Kirchhoff, diagonal).
TREPHINE_HD glm::vec3 diagonalStress(const glm::vec3& s, const Lame& m, MaterialModel model) {
    if (model == MaterialModel::StVenantKirchhoff) {
        const glm::vec3 e = 0.5f * (s * s - 1.0f);
        const float tr = e.x + e.y + e.z;
        return s * (m.lambda * tr + 2.0f * m.mu * e);
    }
    const float J = s.x * s.y * s.z;
    const float lnJ = J > 0.0f ? logf(J) : -30.0f; // J > 0 after clamping; guard anyway
    return m.mu * (s - 1.0f / s) + m.lambda * lnJ / s;
}

/// Cyclic Jacobi eigen-decomposition of a symmetric 3×3 matrix A = V diag(w) Vᵀ (V a rotation).
TREPHINE_HD void symmetricEigen(glm::mat3 A, glm::mat3& V, glm::vec3& w) {
    V = glm::mat3(1.0f);
    for (int sweep = 0; sweep < 8; ++sweep) {
        const float off = A[1][0] * A[1][0] + A[2][0] * A[2][0] + A[2][1] * A[2][1];
        const float diag = A[0][0] * A[0][0] + A[1][1] * A[1][1] + A[2][2] * A[2][2];
        if (off <= 1e-14f * diag) break;
        for (int p = 0; p < 2; ++p)
            for (int q = p + 1; q < 3; ++q) {
                const float apq = A[q][p];
                if (fabsf(apq) < 1e-30f) continue;
                const float theta = (A[q][q] - A[p][p]) / (2.0f * apq);
                const float t = (theta >= 0.0f ? 1.0f : -1.0f) / (fabsf(theta) + sqrtf(theta * theta + 1.0f));
                const float c = 1.0f / sqrtf(t * t + 1.0f), s = t * c;
                // A ← Jᵀ A J with the Givens rotation J in the (p, q) plane.
                for (int k = 0; k < 3; ++k) {
                    const float akp = A[p][k], akq = A[q][k];
                    A[p][k] = c * akp - s * akq;
                    A[q][k] = s * akp + c * akq;
                }
                for (int k = 0; k < 3; ++k) {
                    const float apk = A[k][p], aqk = A[k][q];
                    A[k][p] = c * apk - s * aqk;
                    A[k][q] = s * apk + c * aqk;
                }
                for (int k = 0; k < 3; ++k) {
                    const float vkp = V[p][k], vkq = V[q][k];
                    V[p][k] = c * vkp - s * vkq;
                    V[q][k] = s * vkp + c * vkq;
                }
            }
    }
    w = glm::vec3(A[0][0], A[1][1], A[2][2]);
}

/// F = U diag(σ) Vᵀ with U, V rotations, σ sorted descending, and only σ₂ possibly negative
/// (an inverted element), as Irving et al. 2004 require. Robust to rank-deficient F.
TREPHINE_HD void rotationVariantSvd(const glm::mat3& F, glm::mat3& U, glm::vec3& sigma, glm::mat3& V) {
    glm::vec3 w;
    symmetricEigen(glm::transpose(F) * F, V, w);
    // Sort eigenpairs descending.
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2 - i; ++j)
            if (w[j] < w[j + 1]) {
                const float tw = w[j];
                w[j] = w[j + 1];
                w[j + 1] = tw;
                const glm::vec3 tv = V[j];
                V[j] = V[j + 1];
                V[j + 1] = tv;
            }
    if (glm::determinant(V) < 0.0f) V[2] = -V[2];
    const glm::vec3 s(sqrtf(fmaxf(w.x, 0.0f)), sqrtf(fmaxf(w.y, 0.0f)), sqrtf(fmaxf(w.z, 0.0f)));
    const float eps = 1e-6f * fmaxf(s.x, 1e-30f);
    glm::vec3 u0 = s.x > 1e-30f ? F * V[0] / s.x : glm::vec3(1, 0, 0);
    glm::vec3 u1;
    if (s.y > eps) {
        u1 = F * V[1] / s.y;
    } else { // any unit vector orthogonal to u0
        u1 = fabsf(u0.x) < 0.9f ? glm::cross(u0, glm::vec3(1, 0, 0)) : glm::cross(u0, glm::vec3(0, 1, 0));
    }
    u1 -= glm::dot(u1, u0) * u0;
    const float l1 = glm::length(u1);
    if (l1 > 1e-6f) {
        u1 /= l1;
    } else { // F·v1 numerically parallel to u0: any unit vector orthogonal to u0
        u1 = glm::normalize(fabsf(u0.x) < 0.9f ? glm::cross(u0, glm::vec3(1, 0, 0)) : glm::cross(u0, glm::vec3(0, 1, 0)));
    }
    const glm::vec3 u2 = glm::cross(u0, u1);
    U = glm::mat3(u0, u1, u2);
    sigma = glm::vec3(s.x, s.y, glm::dot(u2, F * V[2])); // negative when F inverts the element
}

/// First Piola–Kirchhoff stress of one element from its displacement gradient H = F − I.
TREPHINE_HD glm::mat3 firstPiolaFromH(const glm::mat3& H, const Lame& m, const StressSettings& st) {
    const float Jm1 = detMinusOne(H);
    if (st.invertible && !(1.0f + Jm1 > st.invertJ)) {
        const glm::mat3 F = glm::mat3(1.0f) + H;
        glm::mat3 U, V;
        glm::vec3 s;
        rotationVariantSvd(F, U, s, V);
        s = glm::max(s, glm::vec3(st.clampSigma));
        const glm::vec3 p = diagonalStress(s, m, st.model);
        return U * glm::mat3(p.x, 0, 0, 0, p.y, 0, 0, 0, p.z) * glm::transpose(V);
    }
    if (st.model == MaterialModel::StVenantKirchhoff) {
        // E = ½(FᵀF − I) = ½(H + Hᵀ + HᵀH), S = λ tr E I + 2μ E, P = F S.
        const glm::mat3 E = 0.5f * (H + glm::transpose(H) + glm::transpose(H) * H);
        const float tr = E[0][0] + E[1][1] + E[2][2];
        const glm::mat3 S = m.lambda * tr * glm::mat3(1.0f) + 2.0f * m.mu * E;
        return S + H * S;
    }
    // Compressible neo-Hookean: P = μ(F − F⁻ᵀ) + λ ln J F⁻ᵀ, with F − F⁻ᵀ = H + Gᵀ Hᵀ for
    // G = F⁻¹ (since G = I − H G), and ln J = log1p(J − 1).
    const glm::mat3 G = glm::inverse(glm::mat3(1.0f) + H);
    const glm::mat3 GT = glm::transpose(G);
    const float lnJ = Jm1 > -1.0f ? log1pf(Jm1) : -30.0f;
    return m.mu * (H + GT * glm::transpose(H)) + m.lambda * lnJ * GT;
}

/// First Piola–Kirchhoff stress P(F) of one element.
TREPHINE_HD glm::mat3 firstPiola(const glm::mat3& F, const Lame& m, const StressSettings& st) {
    return firstPiolaFromH(F - glm::mat3(1.0f), m, st);
}

/// Strain energy density W(F) (J/m³), for energy checks (no clamping: the true energy).
TREPHINE_HD float strainEnergyDensity(const glm::mat3& F, const Lame& m, MaterialModel model) {
    if (model == MaterialModel::StVenantKirchhoff) {
        const glm::mat3 E = 0.5f * (glm::transpose(F) * F - glm::mat3(1.0f));
        const float tr = E[0][0] + E[1][1] + E[2][2];
        float ee = 0.0f;
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) ee += E[c][r] * E[c][r];
        return 0.5f * m.lambda * tr * tr + m.mu * ee;
    }
    const float J = glm::determinant(F);
    if (!(J > 0.0f)) return 1e30f;
    const glm::mat3 C = glm::transpose(F) * F;
    const float I1 = C[0][0] + C[1][1] + C[2][2], lnJ = logf(J);
    return 0.5f * m.mu * (I1 - 3.0f) - m.mu * lnJ + 0.5f * m.lambda * lnJ * lnJ;
}

/// Strain energy density consistent with firstPiola() under the invertible treatment: the
/// energy of the clamped diagonal state where the forces use it (finite through inversion).
TREPHINE_HD float strainEnergyDensity(const glm::mat3& F, const Lame& m, const StressSettings& st) {
    const float J = glm::determinant(F);
    if (st.invertible && !(J > st.invertJ)) {
        glm::mat3 U, V;
        glm::vec3 s;
        rotationVariantSvd(F, U, s, V);
        s = glm::max(s, glm::vec3(st.clampSigma));
        return strainEnergyDensity(glm::mat3(s.x, 0, 0, 0, s.y, 0, 0, 0, s.z), m, st.model);
    }
    return strainEnergyDensity(F, m, st.model);
}

/// The four elastic nodal forces of one element (N).
struct ElementForces {
    glm::vec3 f[4];
};

/// Race-free ways to sum the elements' forces into the nodes (reference section 5.3.2).
enum class Assembly : int {
    Atomic = 0,    ///< elements add into node forces with atomic adds
    Gather = 1,    ///< elements write per-element forces; nodes gather through a CSR incidence list (Fig. 5.8)
    Ell = 2,       ///< the reference's coalesced per-node matrix, one global width (Fig. 5.9)
    SlicedEll = 3, ///< the same with a width per slice of 32 nodes: far less wasted memory
    /// Tiles of kTileElements consecutive elements: a tile sums its corners per node on chip (a
    /// GPU block's shared memory) in a fixed order and writes one partial per (tile, node),
    /// contiguously; a node gathers its few partials. An unstructured mesh's corners scatter the
    /// sliced ELL's stores over the whole matrix; a tile of a renumbered mesh touches ~half as
    /// many nodes as it has corners, and its writes coalesce.
    Tiled = 4,
};

/// Elements per tile of the tiled assembly (a GPU block of this many threads runs one tile).
constexpr int kTileElements = 128;

/// Where an assembly keeps the element phase's forces until the node phase sums them: host
/// pointers for the CPU backend, device pointers for the CUDA one; only the chosen assembly's
/// arrays need be set. The scatter and the gather below are the one body of code both backends
/// run (one loop body, two dispatchers).
struct AssemblyView {
    glm::vec3* nodeForce = nullptr; ///< Atomic: an accumulator per node (the gather zeroes it)
    glm::vec3* elemForce = nullptr; ///< Gather: a slot per element corner (e·4 + k)
    glm::vec3* matrix = nullptr;    ///< Ell / SlicedEll: the per-node matrix (not "slots": a Qt macro)
    const int* incOffset = nullptr; ///< Gather: CSR offsets (N + 1) into incidence
    const int* incidence = nullptr; ///< Gather: element corners incident to each node
    const int* ellSlot = nullptr;   ///< Ell: each corner's slot
    const int* slicedSlot = nullptr; ///< SlicedEll: each corner's slot
    const int* sliceOffset = nullptr; ///< SlicedEll: first slot of each slice of 32 nodes
    const int* sliceWidth = nullptr;  ///< SlicedEll: columns of each slice
    int ellWidth = 0;               ///< Ell: the global width
    int N = 0;                      ///< nodes
    // Tiled: tile t's partials are [tileOffset[t], tileOffset[t+1]); partial p sums the tile's
    // local corners partialCorner[partialCornerOffset[p] .. +1) (local corner = i·4 + k for the
    // tile's i-th element); node n sums partials nodePartial[nodePartialOffset[n] .. +1).
    glm::vec3* partial = nullptr;
    const int* tileOffset = nullptr;
    const int* partialCornerOffset = nullptr;
    const int* partialCorner = nullptr;
    const int* nodePartialOffset = nullptr;
    const int* nodePartial = nullptr;
};

/// Tiled: partial p of a tile from its corners' forces (`corners`: the tile's, local index).
TREPHINE_HD glm::vec3 tilePartialSum(const AssemblyView& v, const glm::vec3* corners, int p) {
    glm::vec3 f(0.0f);
    for (int k = v.partialCornerOffset[p]; k < v.partialCornerOffset[p + 1]; ++k) f += corners[v.partialCorner[k]];
    return f;
}

/// *p += v from many threads: CUDA's atomic add on the device, OpenMP's on the host.
TREPHINE_HD void atomicAddTo(float* p, float v) {
#if defined(__CUDA_ARCH__)
    atomicAdd(p, v);
#elif defined(_OPENMP)
#pragma omp atomic
    *p += v;
#else
    *p += v;
#endif
}

/// Ell / SlicedEll: the slot of each of element e's corners (the array holds them e·4 + k).
template <int A> TREPHINE_HD const int* cornerSlots(const AssemblyView& v, int e) {
    return (A == int(Assembly::Ell) ? v.ellSlot : v.slicedSlot) + 4 * e;
}

/// Ell / SlicedEll: an element's four forces into their slots.
TREPHINE_HD void storeCornerForces(glm::vec3* matrix, const int (&slot)[4], const ElementForces& f) {
    for (int k = 0; k < 4; ++k) matrix[slot[k]] = f.f[k];
}

/// The element phase's scatter: element e's four nodal forces into assembly A's storage.
template <int A>
TREPHINE_HD void scatterElementForces(const AssemblyView& v, int e, const glm::ivec4& t, const ElementForces& f) {
    if constexpr (A == int(Assembly::Ell) || A == int(Assembly::SlicedEll)) {
        const int* s = cornerSlots<A>(v, e);
        const int slot[4] = {s[0], s[1], s[2], s[3]};
        storeCornerForces(v.matrix, slot, f);
    } else {
        for (int k = 0; k < 4; ++k) {
            if constexpr (A == int(Assembly::Atomic)) {
                glm::vec3* dst = &v.nodeForce[t[k]];
                atomicAddTo(&dst->x, f.f[k].x);
                atomicAddTo(&dst->y, f.f[k].y);
                atomicAddTo(&dst->z, f.f[k].z);
            } else {
                v.elemForce[e * 4 + k] = f.f[k];
            }
        }
    }
}

/// The node phase's gather: node n's summed elastic force (Atomic: its accumulator is zeroed
/// for the next step).
template <int A> TREPHINE_HD glm::vec3 gatherNodeForce(const AssemblyView& v, int n) {
    glm::vec3 f(0.0f);
    if constexpr (A == int(Assembly::Atomic)) {
        f = v.nodeForce[n];
        v.nodeForce[n] = glm::vec3(0.0f);
    } else if constexpr (A == int(Assembly::Gather)) {
        for (int k = v.incOffset[n]; k < v.incOffset[n + 1]; ++k) f += v.elemForce[v.incidence[k]];
    } else if constexpr (A == int(Assembly::Tiled)) {
        for (int k = v.nodePartialOffset[n]; k < v.nodePartialOffset[n + 1]; ++k) f += v.partial[v.nodePartial[k]];
    } else if constexpr (A == int(Assembly::Ell)) {
        for (int k = 0; k < v.ellWidth; ++k) f += v.matrix[k * v.N + n];
    } else {
        const int sl = n >> 5, base = v.sliceOffset[sl] + (n & 31), w = v.sliceWidth[sl];
        // Eight loads in flight at a time (a slice is ~20-30 wide); the sum's order is unchanged.
#if defined(__CUDA_ARCH__)
#pragma unroll 8
#endif
        for (int k = 0; k < w; ++k) f += v.matrix[base + k * 32];
    }
    return f;
}

/// Elastic forces from the four nodal displacements (m), float or double.
template <class V>
TREPHINE_HD ElementForces elementForces(const V& u0, const V& u1, const V& u2, const V& u3, const glm::mat3& DmInv, float V0,
                                        const Lame& m, const StressSettings& st) {
    const glm::mat3 Hu = displacementGradient(u0, u1, u2, u3, DmInv);
    const glm::mat3 H = (-V0) * firstPiolaFromH(Hu, m, st) * glm::transpose(DmInv);
    ElementForces out;
    out.f[1] = H[0];
    out.f[2] = H[1];
    out.f[3] = H[2];
    out.f[0] = -(H[0] + H[1] + H[2]);
    return out;
}

enum class Integrator : int { CentralDifference = 0, SemiImplicitEuler = 1 };

/// Per-node coefficients of the explicit update, fixed for a time step dt and mass damping α.
/// Central difference with mass damping, M(x⁺ − 2x + x⁻)/dt² + αM(x⁺ − x⁻)/(2dt) = f, written
/// in increment form  x⁺ = x + Bv·(x − x⁻) + (Cdt2 / m)·f  so that no term of the size of the
/// coordinates is rounded (the textbook x⁺ = A x + B x⁻ + … loses A + B ≠ 1 in float and
/// drifts every node toward the origin with a force of order m·ε·x/dt²).
struct StepCoefficients {
    float dt, alpha;
    float Bv, Cdt2;
};

TREPHINE_HD StepCoefficients stepCoefficients(float dt, float alpha) {
    StepCoefficients c;
    c.dt = dt;
    c.alpha = alpha;
    const float d = 1.0f + 0.5f * alpha * dt;
    c.Bv = (1.0f - 0.5f * alpha * dt) / d;
    c.Cdt2 = dt * dt / d;
    return c;
}

/// Node flags: which components of the position are prescribed (fixed nodes: all three, at
/// their rest position; symmetry planes and sliding contacts: one or two).
enum : unsigned { kNodeFree = 0u, kConstrainX = 1u, kConstrainY = 2u, kConstrainZ = 4u, kNodeConstrained = 7u };

/// The explicit update of one node's displacement `x` (m). `aux` is the previous displacement
/// (central difference) or the velocity (semi-implicit Euler). Constrained components are moved
/// to the `target` displacement, and their aux follows so that their velocity is the prescribed one.
TREPHINE_HD void nodeUpdate(glm::dvec3& x, glm::dvec3& aux, const glm::vec3& force, float mass, unsigned flags,
                            const glm::dvec3& target, const StepCoefficients& c, Integrator integ) {
    const glm::dvec3 xo = x;
    if (flags != kNodeConstrained) {
        const double invm = 1.0 / double(mass);
        const glm::dvec3 f(force);
        if (integ == Integrator::CentralDifference) {
            x = x + double(c.Bv) * (x - aux) + (double(c.Cdt2) * invm) * f;
            aux = xo;
        } else {
            aux = (aux + (double(c.dt) * invm) * f) / (1.0 + double(c.alpha) * double(c.dt)); // damping taken implicitly
            x += double(c.dt) * aux;
        }
    }
    if (flags) {
        for (int k = 0; k < 3; ++k)
            if (flags & (1u << k)) {
                aux[k] = integ == Integrator::CentralDifference ? xo[k] : (target[k] - xo[k]) / double(c.dt);
                x[k] = target[k];
            }
    }
}

// ---- Guards -----------------------------------------------------------------------------------
// The solver's checks between batches (finite state, energy, inverted elements, the current
// stable step, dynamic mass scaling) as one pass over the elements and one over the nodes, so a
// backend runs them where the state lives (a GPU: reductions, nothing read back but the sums).

/// Sums of one guard pass. `criticalStep` is the stable step of the current configuration (the
/// smallest over the elements not wholly prescribed); `scaledStep` the same with each element's
/// step lengthened by its dynamic mass scaling.
struct GuardSums {
    double kinetic = 0, strain = 0;
    int inverted = 0;  ///< elements with det F ≤ 0
    int nonFinite = 0; ///< nodes whose displacement is not finite
    float criticalStep = 3.0e38f, scaledStep = 3.0e38f;
    double maxDisplacement2 = 0; ///< the largest |u|² (m²): a node flung farther than the body is long is a blow-up
};

/// No NaN or infinity in u (x − x is 0 only for finite x), the same test on host and device.
TREPHINE_HD bool finiteDisplacement(const glm::dvec3& u) { return u.x - u.x == 0.0 && u.y - u.y == 0.0 && u.z - u.z == 0.0; }

/// u with its prescribed components at their targets (what a batch may legitimately move a node to).
TREPHINE_HD glm::dvec3 probedDisplacement(const glm::dvec3& u, unsigned flags, const glm::dvec3& target) {
    glm::dvec3 p = u;
    for (int k = 0; k < 3; ++k)
        if (flags & (1u << k)) p[k] = target[k];
    return p;
}

/// How much shorter an element's stable step is in configuration F than at rest (≤ 1): compressed
/// to a smallest stretch σ it is σ times shorter and, for neo-Hookean tissue, its tangent
/// stiffness along that axis grows like 1/σ², so the step shrinks roughly like σ².
TREPHINE_HD float stableStepFactor(const glm::mat3& F, const Lame& l, float clampSigma) {
    const float J = glm::determinant(F);
    if (!(J < 0.95f || J > 1.05f || glm::length(F[0]) < 0.95f || glm::length(F[1]) < 0.95f || glm::length(F[2]) < 0.95f))
        return 1.0f;
    glm::mat3 V;
    glm::vec3 w;
    symmetricEigen(glm::transpose(F) * F, V, w);
    const float smin = fmaxf(sqrtf(fmaxf(fminf(fminf(w.x, w.y), w.z), 0.0f)), clampSigma);
    const float Jc = fmaxf(J, smin * smin * smin);
    const float tangent = l.mu * (1 + 1 / (smin * smin)) + l.lambda * (1 - logf(Jc)) / (smin * smin);
    return fminf(1.0f, smin / sqrtf(fmaxf(tangent / (l.lambda + 2 * l.mu), 1e-6f)));
}

/// One element's part of a guard: strain energy (J), current stable step (s; 3e38 when all four
/// corners are prescribed: such an element moves as told and sets no step), and inversion.
struct ElementGuard {
    double strain;
    float step;
    int inverted;
};
TREPHINE_HD ElementGuard elementGuard(const glm::dvec3& u0, const glm::dvec3& u1, const glm::dvec3& u2, const glm::dvec3& u3,
                                      const glm::mat3& DmInv, float V0, const Lame& l, const StressSettings& st,
                                      float restStep, bool allPrescribed) {
    const glm::mat3 F = glm::mat3(1.0f) + displacementGradient(u0, u1, u2, u3, DmInv);
    ElementGuard g;
    g.inverted = glm::determinant(F) <= 0 ? 1 : 0;
    g.strain = 0;
    g.step = 3.0e38f;
    if (!allPrescribed) {
        g.strain = double(strainEnergyDensity(F, l, st)) * double(V0);
        g.step = restStep * stableStepFactor(F, l, st.clampSigma);
    }
    return g;
}

/// One node's kinetic energy (J); `aux` as in nodeUpdate.
TREPHINE_HD double nodeKinetic(const glm::dvec3& u, const glm::dvec3& aux, float mass, double dt, Integrator integ) {
    const glm::dvec3 v = integ == Integrator::SemiImplicitEuler ? aux : (u - aux) / dt;
    return 0.5 * double(mass) * glm::dot(v, v);
}

/// Dynamic mass scaling of one element whose current stable step is `step`: the mass (kg) it
/// gains so that its step reaches `target` (capped at 10⁴ × its own), and in `scale` the factor
/// by which its step grows (√ of the mass ratio; 1 when it needs none).
TREPHINE_HD double dynamicExtraMass(float step, float target, float elementMass, float& scale) {
    scale = 1.0f;
    if (!(step < target)) return 0.0;
    const double k = double(target) / fmax(double(step), 1e-9);
    const double grow = fmin(k * k - 1.0, 1e4);
    scale = float(sqrt(1.0 + grow));
    return double(elementMass) * grow;
}

/// Node n's mass under dynamic scaling: its base mass plus the corner shares of its elements,
/// added in the incidence list's order (element order). A gather, not atomics: the same sum in
/// the same order on every backend and every run, so a replay or a second simulator of the same
/// push follows the same trajectory bit for bit (float atomics added in arrival order did not).
TREPHINE_HD float scaledNodeMass(float base, const int* incOffset, const int* incidence, const float* cornerMass, int n) {
    float m = base;
    for (int k = incOffset[n]; k < incOffset[n + 1]; ++k) m += cornerMass[incidence[k] >> 2];
    return m;
}

/// A prescribed node's new boundary entry (a sparse boundary update).
struct BoundaryEntry {
    int node;
    unsigned flags;
    glm::dvec3 target;
};

} // namespace trephine::fem
