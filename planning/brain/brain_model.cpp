// SPDX-License-Identifier: GPL-2.0-or-later
#include "planning/brain/brain_model.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "planning/brain/surface.h"
#include "planning/case/patient_case.h"

namespace trephine::brain {
namespace fs = std::filesystem;

namespace {
double since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
} // namespace

TetMesh meshMask(const Image& maskIn, int targetTets, const std::function<glm::dvec3(const glm::dvec3&)>& volumeIndexOf,
                 int* components, const Progress& progress) {
    if (maskIn.pixelType() != PixelType::UInt8) throw Error("mesh: the mask must be uint8");
    if (count(maskIn) == 0) throw Error("mesh: the mask is empty (no voxel > 0)");
    if (targetTets < 100) throw Error("mesh: ask for at least 100 tets");
    if (progress) progress(0.0, "largest component");
    const Image mask = largestComponent(maskIn, components);
    // Surface triangles as large as the faces of the tets asked for: the mean tet edge of a mesh
    // of N tets filling V is L = (6√2 V / N)^⅓, its faces √3/4 L²; the area comes from the
    // undecimated surface.
    if (progress) progress(0.1, "surface");
    const SurfaceMesh full = maskSurface(mask, 0.0);
    double area = 0;
    for (const glm::ivec3& t : full.triangles)
        area += 0.5 * glm::length(glm::cross(full.points[std::size_t(t.y)] - full.points[std::size_t(t.x)],
                                             full.points[std::size_t(t.z)] - full.points[std::size_t(t.x)]));
    const double volume = volumeMm3(mask);
    const double edge = std::cbrt(6.0 * std::sqrt(2.0) * volume / targetTets);
    double triangles = area / (std::sqrt(3.0) / 4.0 * edge * edge);
    auto inside = [&](const glm::dvec3& p) { return mask.samplePatient(p, 0.0) >= 0.5; };
    // Quality refinement makes tets much smaller than TetGen's volume bound, and the surface's
    // density sets a floor on the count: adjust both until the count is within ±8 %.
    double maxVolume = 4.0 * volume / targetTets;
    TetgenOptions to;
    to.targetTets = targetTets;
    TetMesh m;
    double bestErr = 1e30;
    std::string lastError;
    for (int pass = 0; pass < 6; ++pass) {
        // Marching-cubes triangles on a grid of spacing h have about h²/2.2 mm² each.
        const double h = std::sqrt(2.2 * area / std::clamp(triangles, 200.0, 400000.0));
        const SurfaceMesh surface = maskSurface(mask, h);
        if (progress)
            progress(0.15 + 0.13 * pass, "pass " + std::to_string(pass + 1) + ": surface of " + std::to_string(surface.triangles.size()) +
                                             " triangles (" + std::to_string(h).substr(0, 4) + " mm)");
        to.maxVolume = maxVolume;
        TetMesh candidate;
        try {
            candidate = tetrahedralizeSurface(surface, to, inside);
        } catch (const Error& e) {
            // A very coarse or folded surface can fail (self-intersections, nothing left inside);
            // a finer one usually meshes.
            lastError = e.what();
            triangles *= 1.5;
            continue;
        }
        const double f = double(candidate.tetCount()) / targetTets;
        const double err = std::abs(f - 1.0);
        if (err < bestErr) bestErr = err, m = std::move(candidate);
        if (err <= 0.08) break;
        triangles /= std::pow(f, 2.0 / 3.0);
        maxVolume *= f;
    }
    if (m.tets.empty()) throw Error("mesh: TetGen could not mesh the surface at any density tried; last: " + lastError);
    m.volumeCoords.resize(m.positions.size());
    for (std::size_t i = 0; i < m.positions.size(); ++i) m.volumeCoords[i] = glm::vec3(volumeIndexOf(glm::dvec3(m.positions[i])));
    if (progress) progress(1.0, "mesh done");
    return m;
}

std::string BrainModelReport::text() const {
    std::ostringstream s;
    s.setf(std::ios::fixed);
    s.precision(3);
    s << "registration (" << registration.seconds << " s):\n" << registration.log;
    s << "fit: " << 100 * registration.final.inside << " % of the brain mask inside the cavity (target >= 97 %), Dice "
      << registration.final.dice << " (target >= 0.85)\n";
    if (maskComponents > 1) s << "brain mask in CT space had " << maskComponents << " components: kept the largest\n";
    s << "meshing (" << secondsMeshing << " s):\n" << quality.text();
    return s.str();
}

BrainModelReport buildBrainModel(const std::string& folder, const BrainModelOptions& opt, const Progress& progress) {
    auto report = [&](double f, const std::string& s) {
        if (progress) progress(f, s);
    };
    PatientCase c = PatientCase::open(folder);
    if (!c.hasMri() || !c.hasBrainMask()) throw Error(folder + ": the case needs an MRI and a brain mask for the brain model");
    BrainModelReport rep;
    auto t0 = std::chrono::steady_clock::now();
    const Image cavity = segmentIntracranialCavity(c.ct(), opt.cavity, [&](double f, const std::string& s) { report(0.1 * f, s); });
    rep.secondsSegmentation = since(t0);
    rep.registration = registerMriToCt(c.ct(), cavity, c.mri(), c.brainMask(), opt.registration,
                                       [&](double f, const std::string& s) { report(0.1 + 0.5 * f, s); });
    const Image brainCt = brainMaskInCt(c.brainMask(), c.ct().geometry(), rep.registration.ctToMri);
    // The registration's results first: a meshing failure keeps them.
    writeImage(cavity, (fs::path(folder) / "cavity.nrrd").string());
    writeImage(brainCt, (fs::path(folder) / "brain_mask_ct.nrrd").string());
    writeTransform(rep.registration.ctToMri, (fs::path(folder) / "mri_to_ct.tfm").string());
    t0 = std::chrono::steady_clock::now();
    const glm::dmat4 ctToMri = rep.registration.ctToMri;
    const ImageGeometry mriGrid = c.mri().geometry();
    TetMesh mesh = meshMask(brainCt, opt.targetTets,
                            [&](const glm::dvec3& p) { return mriGrid.patientToIndex(glm::dvec3(ctToMri * glm::dvec4(p, 1.0))); },
                            &rep.maskComponents, [&](double f, const std::string& s) { report(0.6 + 0.38 * f, s); });
    rep.secondsMeshing = since(t0);
    rep.quality = meshQuality(mesh);

    report(0.98, "writing the brain model");
    writeVtu(mesh, (fs::path(folder) / "brain.vtu").string());
    const std::string caseFile = (fs::path(folder) / "case.json").string();
    nlohmann::json j;
    {
        std::ifstream f(caseFile);
        j = nlohmann::json::parse(f);
    }
    j["brain"] = {{"cavity", "cavity.nrrd"},
                  {"brain_mask_ct", "brain_mask_ct.nrrd"},
                  {"transform", "mri_to_ct.tfm"},
                  {"transform_direction", "CT patient (fixed) -> MRI patient (moving), LPS"},
                  {"mesh", "brain.vtu"},
                  {"mesh_tets", mesh.tetCount()},
                  {"fit_inside", rep.registration.final.inside},
                  {"fit_dice", rep.registration.final.dice},
                  {"mutual_information_kept", rep.registration.miKept}};
    writeTextAtomically(caseFile, j.dump(2) + "\n");
    report(1.0, "brain model built");
    return rep;
}

} // namespace trephine::brain
