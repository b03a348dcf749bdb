// SPDX-License-Identifier: GPL-2.0-or-later
#include "planning/case/patient_case.h"
#include <stdio.h>
#include <fcntl.h>
#include <cstring>
#include <csignal>
#include <cerrno>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include <nlohmann/json.hpp>

namespace trephine {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kCaseVersion = 1;

std::string sourceStamp(const std::string& path) {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    const auto t = fs::last_write_time(path, ec);
    std::ostringstream s;
    s << size << ":" << t.time_since_epoch().count();
    return s.str();
}

std::string nowIso() {
    const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    return buf;
}

json geometryJson(const Image& im) {
    const ImageGeometry& g = im.geometry();
    json d = json::array();
    for (int c = 0; c < 3; ++c) d.push_back({g.direction[c][0], g.direction[c][1], g.direction[c][2]});
    auto [lo, hi] = im.valueRange();
    return {{"dims", {g.dims.x, g.dims.y, g.dims.z}},
            {"spacing", {g.spacing.x, g.spacing.y, g.spacing.z}},
            {"origin", {g.origin.x, g.origin.y, g.origin.z}},
            {"direction_columns", d},
            {"pixel_type", toString(im.pixelType())},
            {"modality", toString(im.modality())},
            {"value_range", {lo, hi}}};
}

CaseVolumeInfo volumeInfo(const json& j, const std::string& key, const std::string& caseFile) {
    if (!j.is_object() || !j.contains("file") || !j["file"].is_string())
        throw Error(caseFile + ": volumes." + key + " lacks a 'file' string");
    CaseVolumeInfo v;
    v.file = j["file"].get<std::string>();
    if (v.file.find("..") != std::string::npos || (!v.file.empty() && v.file[0] == '/'))
        throw Error(caseFile + ": volumes." + key + ".file '" + v.file + "' must be a plain name inside the case folder");
    v.source = j.value("source", "");
    v.sourceStamp = j.value("source_stamp", "");
    return v;
}

Image loadVolume(const std::string& folder, const CaseVolumeInfo& v, Modality m) {
    LoadedImage li = readImage((fs::path(folder) / v.file).string());
    li.image.setModality(m);
    return std::move(li.image);
}

} // namespace

void DefaultCaseSources::check() const {
    struct Item { const std::string& path; const char* pkg; };
    for (const Item& it : {Item{ct, "invesalius-examples"}, Item{mri, "mricron-data"}, Item{brainMask, "mricron-data"}}) {
        std::error_code ec;
        if (!fs::exists(it.path, ec))
            throw Error(it.path + ": default-case scan not found; it comes with the Debian package '" +
                        std::string(it.pkg) + "' (run scripts/setup)" +
                        (std::string(it.pkg) == "invesalius-examples"
                             ? "; if /usr/share/doc is excluded by dpkg (path-exclude), allow it and reinstall"
                             : ""));
    }
}

CaseBuildOptions defaultCaseOptions(const DefaultCaseSources& src) {
    src.check();
    CaseBuildOptions o;
    o.ct = src.ct;
    o.mri = src.mri;
    o.brainMask = src.brainMask;
    o.name = "default";
    return o;
}

PatientCase PatientCase::open(const std::string& folder) {
    const std::string file = (fs::path(folder) / "case.json").string();
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) throw Error(folder + ": case folder not found");
    if (!fs::exists(file, ec)) throw Error(file + ": not found (is " + folder + " a Trephine case?)");
    PatientCase c = fromJson(readTextFile(file), folder, file);
    for (const CaseVolumeInfo* vi : {&c.m_ct, c.m_mri ? &*c.m_mri : nullptr, c.m_brainMask ? &*c.m_brainMask : nullptr})
        if (vi && !fs::exists(fs::path(folder) / vi->file, ec))
            throw Error(file + ": names volume '" + vi->file + "', which is missing from the case folder");
    return c;
}

PatientCase PatientCase::fromJson(const std::string& text, const std::string& folder, const std::string& file) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        throw Error(file + ": not valid JSON (" + e.what() + ")");
    }
    try {
        if (!j.is_object() || j.value("format", "") != "trephine-case")
            throw Error(file + ": not a Trephine case file (format must be 'trephine-case')");
        if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() > kCaseVersion)
            throw Error(file + ": unsupported case version (this build reads up to " + std::to_string(kCaseVersion) + ")");
        if (!j.contains("volumes") || !j["volumes"].is_object() || !j["volumes"].contains("ct"))
            throw Error(file + ": has no volumes.ct");
        PatientCase c;
        c.m_folder = folder;
        c.m_name = j.value("name", fs::path(folder).filename().string());
        const json& v = j["volumes"];
        c.m_ct = volumeInfo(v["ct"], "ct", file);
        if (v.contains("mri")) c.m_mri = volumeInfo(v["mri"], "mri", file);
        if (v.contains("brain_mask")) c.m_brainMask = volumeInfo(v["brain_mask"], "brain_mask", file);
        if (j.contains("brain") && j["brain"].is_object()) {
            const json& b = j["brain"];
            auto name = [&](const char* key) {
                if (!b.contains(key) || !b[key].is_string() || b[key].get<std::string>().empty())
                    throw Error(file + ": brain." + key + " is missing or not a file name");
                const std::string n = b[key].get<std::string>();
                if (fs::path(n).is_absolute() || n.find("..") != std::string::npos)
                    throw Error(file + ": brain." + key + " must name a file inside the case folder, not '" + n + "'");
                return n;
            };
            c.m_brain = BrainFiles{name("mesh"), name("brain_mask_ct"), name("cavity"), name("transform")};
        }
        if (j.contains("risk")) {
            const json& r = j["risk"];
            if (!r.is_object() || !r.contains("structures") || !r["structures"].is_array())
                throw Error(file + ": risk.structures must be a list");
            for (const json& e : r["structures"]) {
                if (!e.is_object() || !e.contains("name") || !e["name"].is_string() || !e.contains("sdf") || !e["sdf"].is_string())
                    throw Error(file + ": each of risk.structures needs a name and an sdf file");
                const std::string n = e["sdf"].get<std::string>();
                if (n.empty() || fs::path(n).is_absolute() || n.find("..") != std::string::npos)
                    throw Error(file + ": risk structure '" + e["name"].get<std::string>() + "' must name a file inside the case folder, not '" + n + "'");
                c.m_risk.push_back({e["name"].get<std::string>(), n});
            }
        }
        if (v["ct"].contains("window") && v["ct"]["window"].is_array() && v["ct"]["window"].size() == 2) {
            c.ctWindowLevel = v["ct"]["window"][0].get<double>();
            c.ctWindowWidth = v["ct"]["window"][1].get<double>();
        }
        return c;
    } catch (const json::exception& e) { // a field of the wrong type
        throw Error(file + ": " + e.what());
    }
}

bool PatientCase::hasBrainModel() const {
    if (!m_brain) return false;
    std::error_code ec;
    for (const std::string* f : {&m_brain->mesh, &m_brain->brainMaskCt, &m_brain->cavity, &m_brain->transform})
        if (!fs::exists(fs::path(m_folder) / *f, ec)) return false;
    return true;
}

std::string PatientCase::brainFile(const std::string BrainFiles::*which, const char* what) const {
    if (!m_brain)
        throw Error(m_folder + ": the case has no brain model (run 'trephine case register --case " + m_folder + "')");
    const fs::path p = fs::path(m_folder) / ((*m_brain).*which);
    std::error_code ec;
    if (!fs::exists(p, ec))
        throw Error(p.string() + ": the case's " + what + " is missing (rebuild the brain model: 'trephine case register --case " +
                    m_folder + "')");
    return p.string();
}
std::string PatientCase::brainMeshPath() const { return brainFile(&BrainFiles::mesh, "brain mesh"); }
std::string PatientCase::brainMaskCtPath() const { return brainFile(&BrainFiles::brainMaskCt, "brain mask on the CT grid"); }
std::string PatientCase::cavityPath() const { return brainFile(&BrainFiles::cavity, "intracranial cavity"); }
std::string PatientCase::transformPath() const { return brainFile(&BrainFiles::transform, "MRI-to-CT transform"); }
std::string PatientCase::riskPath(const RiskFile& f) const {
    const fs::path p = fs::path(m_folder) / f.sdf;
    std::error_code ec;
    if (!fs::exists(p, ec))
        throw Error(p.string() + ": the case's structure '" + f.name + "' is missing (run 'trephine case risk --case " + m_folder + "')");
    return p.string();
}
std::string PatientCase::planPath() const { return (fs::path(m_folder) / kPlanFile).string(); }

const Image& PatientCase::ct() const {
    if (!m_ctImage) m_ctImage = loadVolume(m_folder, m_ct, Modality::CT);
    return *m_ctImage;
}
const Image& PatientCase::mri() const {
    if (!m_mri) throw Error(m_folder + ": case has no MRI");
    if (!m_mriImage) m_mriImage = loadVolume(m_folder, *m_mri, Modality::MR);
    return *m_mriImage;
}
const Image& PatientCase::brainMask() const {
    if (!m_brainMask) throw Error(m_folder + ": case has no brain mask");
    if (!m_maskImage) m_maskImage = loadVolume(m_folder, *m_brainMask, Modality::Mask);
    return *m_maskImage;
}

CaseBuildResult buildCase(const CaseBuildOptions& opts, const std::string& outFolder, const ProgressFn& progress) {
    auto report = [&](double f, const std::string& s) {
        if (progress) progress(f, s);
    };
    if (opts.ct.empty()) throw Error("case build: a CT is required (--ct FILE or --default)");
    if (!opts.brainMask.empty() && opts.mri.empty()) throw Error("case build: --brain-mask needs --mri");
    if (outFolder.empty()) throw Error("case build: --out DIR is required");
    const fs::path out = fs::absolute(outFolder);

    // Reuse an up-to-date case: same sources, unchanged on disk.
    std::error_code ec;
    if (!opts.force && fs::exists(out / "case.json", ec)) {
        try {
            std::ifstream f(out / "case.json");
            json j = json::parse(f);
            const json& v = j.at("volumes");
            auto same = [&](const char* key, const std::string& src) {
                if (src.empty()) return !v.contains(key);
                return v.contains(key) && v[key].value("source", "") == fs::absolute(src).string() &&
                       v[key].value("source_stamp", "") == sourceStamp(src) &&
                       fs::exists(out / v[key].value("file", "?"));
            };
            if (j.value("version", 0) == kCaseVersion && same("ct", opts.ct) && same("mri", opts.mri) &&
                same("brain_mask", opts.brainMask)) {
                report(1.0, "case is up to date");
                return {out.string(), true};
            }
        } catch (const std::exception&) {
            // An unreadable old case is simply rebuilt.
        }
    }

    fs::create_directories(out.parent_path(), ec);
    // Leftovers of builds that were killed: their process is gone.
    for (fs::directory_iterator it(out.parent_path(), ec), end; !ec && it != end; it.increment(ec)) {
        const std::string f = it->path().filename().string(), prefix = "." + out.filename().string() + ".building-";
        if (f.rfind(prefix, 0) != 0) continue;
        const long pid = std::strtol(f.c_str() + prefix.size(), nullptr, 10);
        if (pid > 0 && pid != long(::getpid()) && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH) fs::remove_all(it->path(), ec);
    }
    ec.clear();
    const fs::path tmp = out.parent_path() / ("." + out.filename().string() + ".building-" + std::to_string(::getpid()));
    fs::remove_all(tmp, ec);
    if (!fs::create_directory(tmp, ec)) throw Error(tmp.string() + ": cannot create the case folder: " + ec.message());
    try {
        json volumes;
        report(0.0, "reading CT " + opts.ct);
        LoadedImage ct = readImage(opts.ct, [&](double f, const std::string& s) { report(0.35 * f, s); });
        if (ct.image.modality() == Modality::MR) throw Error(opts.ct + ": is an MR image, expected a CT");
        ct.image.setModality(Modality::CT);
        if (ct.image.pixelType() != PixelType::Int16)
            throw Error(opts.ct + ": CT must hold int16 Hounsfield units, found " + std::string(toString(ct.image.pixelType())));
        report(0.35, "writing ct.nrrd");
        writeImage(ct.image, (tmp / "ct.nrrd").string());
        volumes["ct"] = geometryJson(ct.image);
        volumes["ct"]["file"] = "ct.nrrd";
        volumes["ct"]["source"] = fs::absolute(opts.ct).string();
        volumes["ct"]["source_stamp"] = sourceStamp(opts.ct);
        volumes["ct"]["description"] = ct.meta.description;
        if (ct.meta.windowLevel && ct.meta.windowWidth) volumes["ct"]["window"] = {*ct.meta.windowLevel, *ct.meta.windowWidth};

        std::optional<ImageGeometry> mriGrid;
        if (!opts.mri.empty()) {
            report(0.5, "reading MRI " + opts.mri);
            LoadedImage mri = readImage(opts.mri);
            mri.image.setModality(Modality::MR);
            mriGrid = mri.image.geometry();
            report(0.65, "writing mri.nrrd");
            writeImage(mri.image, (tmp / "mri.nrrd").string());
            volumes["mri"] = geometryJson(mri.image);
            volumes["mri"]["file"] = "mri.nrrd";
            volumes["mri"]["source"] = fs::absolute(opts.mri).string();
            volumes["mri"]["source_stamp"] = sourceStamp(opts.mri);
        }
        if (!opts.brainMask.empty()) {
            report(0.75, "reading brain mask " + opts.brainMask);
            LoadedImage m = readImage(opts.brainMask);
            if (!m.image.geometry().sameGrid(*mriGrid, 1e-3)) {
                const auto& a = m.image.geometry().dims;
                const auto& b = mriGrid->dims;
                std::ostringstream s;
                s << opts.brainMask << ": brain mask does not share the MRI's voxel grid (" << a.x << "x" << a.y << "x"
                  << a.z << " vs " << b.x << "x" << b.y << "x" << b.z << ", or different spacing/origin/direction)";
                throw Error(s.str());
            }
            std::vector<std::uint8_t> bin(std::size_t(m.image.geometry().voxelCount()));
            std::size_t inside = 0;
            std::visit([&](const auto& v) {
                for (std::size_t i = 0; i < v.size(); ++i) inside += (bin[i] = v[i] > 0 ? 1 : 0);
            }, m.image.buffer());
            if (inside == 0) throw Error(opts.brainMask + ": brain mask is empty (no voxel > 0)");
            Image mask(m.image.geometry(), std::move(bin), Modality::Mask);
            report(0.9, "writing brain_mask.nrrd");
            writeImage(mask, (tmp / "brain_mask.nrrd").string());
            volumes["brain_mask"] = geometryJson(mask);
            volumes["brain_mask"]["file"] = "brain_mask.nrrd";
            volumes["brain_mask"]["source"] = fs::absolute(opts.brainMask).string();
            volumes["brain_mask"]["source_stamp"] = sourceStamp(opts.brainMask);
            volumes["brain_mask"]["voxels_inside"] = inside;
        }
        json j = {{"format", "trephine-case"}, {"version", kCaseVersion}, {"name", opts.name},
                  {"created", nowIso()}, {"frame", "LPS mm"}, {"volumes", volumes}};
        writeTextAtomically((tmp / "case.json").string(), j.dump(2) + "\n");

        // Swap in, atomically: the complete new case and the old one trade places in one step
        // (renameat2 RENAME_EXCHANGE), so a kill at any moment leaves one whole case at `out`.
        const bool hadOld = fs::exists(out, ec);
        if (hadOld) {
            // What people made in the old case goes on with the new one: the plan (and its
            // unsaved autosave), the training history and reference, sessions that did not end,
            // session reports and recordings. Copied, not moved: until the swap the old case keeps
            // them whole. (Derived files — the brain model, the risk maps — are rebuilt.)
            report(0.95, "keeping the plan and the sessions of the old case");
            for (const fs::directory_entry& e : fs::directory_iterator(out, ec)) {
                const std::string name = e.path().filename().string();
                const bool keep = name == PatientCase::kPlanFile || name == "plan.unsaved.json" || name == "sessions" || name == "reference" ||
                                  name.rfind("session_", 0) == 0;
                if (!keep || fs::exists(tmp / name)) continue;
                std::error_code cec;
                fs::copy(e.path(), tmp / name, fs::copy_options::recursive | fs::copy_options::copy_symlinks, cec);
                if (cec) throw Error(e.path().string() + ": cannot keep it for the rebuilt case (" + cec.message() + "); the old case is unchanged");
            }
            if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, out.c_str(), RENAME_EXCHANGE) != 0)
                throw Error(out.string() + ": cannot replace the existing case: " + std::strerror(errno));
            fs::remove_all(tmp, ec); // now the old case
        } else {
            fs::rename(tmp, out, ec);
            if (ec) throw Error(out.string() + ": cannot move the new case into place: " + ec.message());
        }
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }
    report(1.0, "case built");
    return {out.string(), false};
}

} // namespace trephine
