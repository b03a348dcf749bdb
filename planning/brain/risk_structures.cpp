// SPDX-License-Identifier: GPL-2.0-or-later
#include "planning/brain/risk_structures.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "planning/brain/masks.h"
#include "planning/brain/registration.h"
#include "planning/case/image_io.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "simulation/image/distance_map.h"

namespace fs = std::filesystem;

namespace trephine::brain {
namespace {

const auto kInside = [](double v) { return v > 0.5; };

Image maskLike(const ImageGeometry& g, std::vector<std::uint8_t> bits) { return Image(g, std::move(bits), Modality::Mask); }

std::string fileNameFor(const std::string& name) {
    std::string s = "risk_";
    for (char ch : name) s += std::isalnum(static_cast<unsigned char>(ch)) ? char(std::tolower(static_cast<unsigned char>(ch))) : '_';
    return s + ".nrrd";
}

/// Writes the structure's signed distance, lists it in case.json (replacing one of that name) and
/// rewrites the Slicer label map of all of them.
void saveStructure(const std::string& folder, const std::string& name, const Image& mask) {
    const std::string file = fileNameFor(name);
    writeImage(signedDistanceMm(mask, kInside), (fs::path(folder) / file).string());
    const std::string caseFile = (fs::path(folder) / "case.json").string();
    nlohmann::json j;
    {
        std::ifstream f(caseFile);
        j = nlohmann::json::parse(f);
    }
    nlohmann::json list = nlohmann::json::array();
    if (j.contains("risk") && j["risk"].contains("structures"))
        for (const auto& e : j["risk"]["structures"])
            if (e.value("name", "") != name) list.push_back(e);
    list.push_back({{"name", name}, {"sdf", file}, {"volume_ml", volumeMm3(mask) / 1000.0}});
    // One label map with every structure (1, 2, ... in list order; a voxel in several takes the last).
    const ImageGeometry& g = mask.geometry();
    std::vector<std::uint8_t> labels(g.voxelCount(), 0);
    nlohmann::json names = nlohmann::json::object();
    for (std::size_t s = 0; s < list.size(); ++s) {
        const std::string n = list[s]["name"].get<std::string>();
        const Image sdf = n == name ? Image() : readImage((fs::path(folder) / list[s]["sdf"].get<std::string>()).string()).image;
        for (std::size_t i = 0; i < labels.size(); ++i) {
            const bool in = n == name ? mask.pixels<std::uint8_t>()[i] != 0 : sdf.pixels<float>()[i] < 0.0f;
            if (in) labels[i] = std::uint8_t(s + 1);
        }
        names[std::to_string(s + 1)] = n;
    }
    writeImage(maskLike(g, std::move(labels)), (fs::path(folder) / "risk_labels.nrrd").string());
    j["risk"] = {{"structures", list}, {"labels", "risk_labels.nrrd"}, {"label_names", names}};
    writeTextAtomically(caseFile, j.dump(2) + "\n");
}

/// Three-class k-means of the values (CSF, grey, white matter), started at the 10th, 50th and
/// 90th percentiles.
void kMeans3(std::vector<float> v, double (&c)[3]) {
    if (v.size() < 30) throw Error("risk structures: too few MRI samples inside the brain mask");
    std::sort(v.begin(), v.end());
    for (int k = 0; k < 3; ++k) c[k] = v[std::size_t(double(v.size() - 1) * (0.1 + 0.4 * k))];
    for (int it = 0; it < 50; ++it) {
        double sum[3] = {0, 0, 0};
        std::size_t n[3] = {0, 0, 0};
        const double b01 = 0.5 * (c[0] + c[1]), b12 = 0.5 * (c[1] + c[2]);
        for (float x : v) {
            const int k = x < b01 ? 0 : x < b12 ? 1 : 2;
            sum[k] += x, ++n[k];
        }
        double moved = 0;
        for (int k = 0; k < 3; ++k)
            if (n[k]) moved = std::max(moved, std::abs(sum[k] / double(n[k]) - c[k])), c[k] = sum[k] / double(n[k]);
        if (moved < 1e-6 * (std::abs(c[2]) + 1.0)) break;
    }
}

} // namespace

std::string RiskSegmentationReport::text() const {
    char b[400];
    std::snprintf(b, sizeof b,
                  "MRI classes inside the brain: CSF %.0f, grey matter %.0f, white matter %.0f; CSF below %.0f\n"
                  "ventricles %.1f ml, sulcal CSF %.1f ml (%.1f s)\n",
                  classMeans[0], classMeans[1], classMeans[2], csfThreshold, ventriclesMl, sulciMl, seconds);
    return b;
}

RiskSegmentationReport segmentRiskStructures(const std::string& folder, const std::function<void(double, const std::string&)>& progress) {
    auto report = [&](double f, const std::string& s) {
        if (progress) progress(f, s);
    };
    const auto t0 = std::chrono::steady_clock::now();
    const PatientCase c = PatientCase::open(folder);
    if (!c.hasMri()) throw Error(folder + ": the case has no MRI to find the ventricles and sulci in");
    report(0.0, "reading the brain mask and the registration");
    const Image brainCt = readImage(c.brainMaskCtPath()).image;
    const glm::dmat4 ctToMri = readTransform(c.transformPath());
    const Image& mri = c.mri();
    const ImageGeometry& g = brainCt.geometry();
    if (!g.sameGrid(c.ct().geometry())) throw Error(c.brainMaskCtPath() + ": not on the CT's grid");
    const auto& in = brainCt.pixels<std::uint8_t>();

    report(0.1, "sampling the MRI inside the brain");
    std::vector<float> value(g.voxelCount(), 0.0f), samples;
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) {
                const std::size_t n = g.linearIndex(i, j, k);
                if (!in[n]) continue;
                const glm::dvec3 p = g.indexToPatient(glm::dvec3(i, j, k));
                value[n] = float(mri.samplePatient(glm::dvec3(ctToMri * glm::dvec4(p, 1.0)), 0.0));
                samples.push_back(value[n]);
            }
    RiskSegmentationReport r;
    kMeans3(samples, r.classMeans);
    r.csfThreshold = 0.5 * (r.classMeans[0] + r.classMeans[1]);

    report(0.3, "the depth inside the brain");
    const Image sdfBrain = signedDistanceMm(brainCt, kInside);
    const auto& depth = sdfBrain.pixels<float>(); // negative inside
    // The ventricles: the CSF more than 10 mm inside the brain, opened by a 1.5 mm ball (which
    // cuts the interhemispheric fissure and the deep sulci, sheets of CSF a few millimetres
    // thick, from the ventricles' bodies and horns), its largest part, grown back by 2 mm through
    // CSF more than 3 mm deep (what the opening took off their walls). Joining the ventricles to
    // the outside through CSF does not tell them apart: the foramina and the partial volume of
    // the 1.5 mm slices join them to the cisterns. The rest of the CSF inside the brain is sulcal.
    std::vector<std::uint8_t> csf(g.voxelCount(), 0), deep(g.voxelCount(), 0), allowed(g.voxelCount(), 0);
    for (std::size_t n = 0; n < csf.size(); ++n) {
        csf[n] = in[n] && double(value[n]) < r.csfThreshold;
        deep[n] = csf[n] && depth[n] < -10.0f;
        allowed[n] = csf[n] && depth[n] < -3.0f;
    }
    report(0.45, "the ventricles");
    Image vent = largestComponent(opening(maskLike(g, std::move(deep)), 1.5));
    const Image allowedImg = maskLike(g, std::move(allowed));
    for (int it = 0; it < 2; ++it) vent = logicalAnd(dilate(vent, 1.0), allowedImg);
    std::vector<std::uint8_t> sulci(csf);
    const auto& v = vent.pixels<std::uint8_t>();
    for (std::size_t n = 0; n < sulci.size(); ++n) sulci[n] = sulci[n] && !v[n];
    const Image sulciImg = maskLike(g, std::move(sulci));
    r.ventriclesMl = volumeMm3(vent) / 1000.0;
    r.sulciMl = volumeMm3(sulciImg) / 1000.0;
    if (r.ventriclesMl <= 0.0) throw Error(folder + ": no ventricles found in the MRI (is it a T1-weighted scan?)");
    report(0.6, "distance maps of the ventricles");
    saveStructure(folder, "ventricles", vent);
    report(0.8, "distance maps of the sulci");
    saveStructure(folder, "sulci", sulciImg);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report(1.0, "structures at risk saved");
    return r;
}

void addRiskMask(const std::string& folder, const std::string& name, const std::string& maskPath) {
    if (name.empty()) throw Error("add-mask: the structure needs a name (--name)");
    const PatientCase c = PatientCase::open(folder);
    const Image m = readImage(maskPath).image;
    const ImageGeometry& a = m.geometry();
    const ImageGeometry& b = c.ct().geometry();
    auto v3 = [](const glm::dvec3& x) {
        char s[96];
        std::snprintf(s, sizeof s, "%g x %g x %g", x.x, x.y, x.z);
        return std::string(s);
    };
    if (a.dims != b.dims)
        throw Error(maskPath + ": " + v3(glm::dvec3(a.dims)) + " voxels, the case's CT has " + v3(glm::dvec3(b.dims)) +
                    " (resample the mask onto the CT first)");
    if (!a.sameGrid(b))
        throw Error(maskPath + ": not in the CT's frame (spacing " + v3(a.spacing) + " mm, origin " + v3(a.origin) + "; the CT: " +
                    v3(b.spacing) + " mm, " + v3(b.origin) + ", or other directions)");
    std::vector<std::uint8_t> bits(a.voxelCount(), 0);
    std::size_t inside = 0;
    for (int k = 0; k < a.dims.z; ++k)
        for (int j = 0; j < a.dims.y; ++j)
            for (int i = 0; i < a.dims.x; ++i) {
                const bool on = m.at(i, j, k) != 0.0;
                bits[a.linearIndex(i, j, k)] = on;
                inside += on;
            }
    if (inside == 0) throw Error(maskPath + ": the mask is empty (no non-zero voxel)");
    Image mask = maskLike(b, std::move(bits));
    saveStructure(folder, name, mask);
}

std::vector<risk::Structure> loadRiskStructures(const PatientCase& c) {
    std::vector<risk::Structure> out;
    for (const PatientCase::RiskFile& f : c.riskFiles()) {
        const std::string path = c.riskPath(f);
        Image sdf = readImage(path).image;
        if (sdf.pixelType() != PixelType::Float32 || !sdf.geometry().sameGrid(c.ct().geometry()))
            throw Error(path + ": not a distance map on the CT's grid (run 'trephine case risk --case " + c.folder() + "')");
        out.push_back({f.name, std::move(sdf)});
    }
    return out;
}

} // namespace trephine::brain
