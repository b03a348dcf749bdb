// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/quality_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <vtkRenderWindow.h>
#include <vtkCamera.h>
#include <vtkRenderer.h>
#include <vtkOpenGLRenderWindow.h>

#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "viewer/core/offscreen.h"

namespace trephine::app {

using session::TradePoint;
using session::TradeTable;

const char* skullComponent(viewer::VolumeMode mode) { return mode == viewer::VolumeMode::Isosurface ? kSkullIso : kSkullFvr; }

void applyKnobs(viewer::VolumeScene& scene, const std::map<std::string, double>& knobs) {
    viewer::RigidVolumeMapper* m = scene.mapper();
    for (const auto& [name, v] : knobs) {
        if (!std::isfinite(v)) throw Error("quality knob " + name + ": value is not finite");
        if (name == "sample_mm") {
            if (v <= 0) throw Error("quality knob sample_mm " + std::to_string(v) + ": must be positive");
            scene.setSampleDistance(v);
        } else if (name == "jitter") {
            m->SetJitter(v);
        } else if (name == "refine") {
            m->SetRefinement(v != 0);
        } else if (name == "image_sample") {
            if (v < 1 || v > 8) throw Error("quality knob image_sample " + std::to_string(v) + ": must lie in [1, 8]");
            m->SetImageSampleDistance(float(v));
        } else if (name == "substep_vox") {
            m->SetSubStepping(v > 0);
            if (v > 0) m->SetSubStepVoxels(v);
        } else if (name == "whole_ray") {
            m->SetBrickTraversal(v != 0);
        } else if (name == "interpolated") {
            // a mark, not a knob: the setting lies between measured ones (session::interpolated)
        } else {
            throw Error("quality knob " + name + ": unknown (sample_mm, jitter, refine, substep_vox, whole_ray, image_sample)");
        }
    }
}

double psnr(const viewer::RgbImage& a, const viewer::RgbImage& b) {
    if (a.width != b.width || a.height != b.height || a.rgb.size() != b.rgb.size())
        throw Error("psnr: images of different sizes (" + std::to_string(a.width) + "×" + std::to_string(a.height) + " and " +
                    std::to_string(b.width) + "×" + std::to_string(b.height) + ")");
    double se = 0;
    for (std::size_t i = 0; i < a.rgb.size(); ++i) {
        const double d = (double(a.rgb[i]) - double(b.rgb[i])) / 255.0;
        se += d * d;
    }
    if (se == 0) return std::numeric_limits<double>::infinity();
    return -10.0 * std::log10(se / double(a.rgb.size()));
}

namespace {

struct Candidate {
    std::string label;
    std::map<std::string, double> knobs;
};

std::string mmLabel(double mm) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2f mm", mm);
    return b;
}

std::string isdLabel(double isd) {
    if (isd == 1) return "";
    char b[48];
    std::snprintf(b, sizeof b, ", 1/%.3g resolution", isd);
    return b;
}

// FVR: jittered (the pane's default: no woodgrain), step × image sample distance (VTK renders
// the volume at 1/isd of the pixels and scales it up).
std::vector<Candidate> fvrCandidates(bool quick) {
    std::vector<Candidate> c;
    const std::vector<double> steps = quick ? std::vector<double>{0.5, 1, 2, 4} : std::vector<double>{0.5, 0.75, 1, 1.5, 2, 3, 4};
    const std::vector<double> isds = quick ? std::vector<double>{1, 2} : std::vector<double>{1, 1.25, 1.5};
    for (double s : steps)
        for (double isd : isds) c.push_back({mmLabel(s) + isdLabel(isd), {{"sample_mm", s}, {"jitter", 1}, {"image_sample", isd}}});
    return c;
}

// Isosurfaces: refined with sub-steps at each step and image sample distance, and refined alone
// (cheaper, coarser crossings) at full resolution from 1.5 mm.
std::vector<Candidate> isoCandidates(bool quick) {
    std::vector<Candidate> c;
    const std::vector<double> steps = quick ? std::vector<double>{0.5, 1, 2, 4} : std::vector<double>{0.25, 0.5, 1, 1.5, 2, 3, 4};
    const std::vector<double> isds = quick ? std::vector<double>{1, 2} : std::vector<double>{1, 1.5};
    for (double s : steps) {
        for (double isd : isds)
            c.push_back({mmLabel(s) + " refined, sub-steps 0.5 vox" + isdLabel(isd),
                         {{"sample_mm", s}, {"refine", 1}, {"substep_vox", 0.5}, {"jitter", 0}, {"image_sample", isd}}});
        if (s >= 1.5) // finer, refinement alone is dominated by sub-steps (measured: 47.6 dB at 1.1 s vs 70 dB at 0.38 s)
            c.push_back({mmLabel(s) + " refined", {{"sample_mm", s}, {"refine", 1}, {"substep_vox", 0}, {"jitter", 0}, {"image_sample", 1}}});
    }
    return c;
}

struct Rig {
    vtkSmartPointer<vtkRenderWindow> window;
    vtkSmartPointer<vtkRenderer> renderer = vtkSmartPointer<vtkRenderer>::New();
    std::unique_ptr<viewer::VolumeScene> scene;
    Rig(int w, int h) : window(viewer::newOffscreenWindow(w, h)) {
        window->AddRenderer(renderer);
        scene = std::make_unique<viewer::VolumeScene>(renderer);
    }
    // Two renders (the first builds the shaders a knob may have changed), the second timed.
    viewer::RgbImage render(double* ms) {
        window->Render();
        const auto t0 = std::chrono::steady_clock::now();
        window->Render();
        if (ms) *ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        return viewer::capture(window);
    }
};

std::string rendererString(vtkRenderWindow* w) {
    const char* r = w->ReportCapabilities();
    if (!r) return "unknown";
    const std::string caps(r);
    const auto p = caps.find("OpenGL renderer string:");
    if (p == std::string::npos) return "unknown";
    std::string s = caps.substr(p + 24, caps.find('\n', p) - p - 24);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.pop_back();
    while (!s.empty() && s.front() == ' ') s.erase(s.begin());
    return s;
}

std::string today() {
    const std::time_t t = std::time(nullptr);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%d", std::gmtime(&t));
    return b;
}

} // namespace

std::vector<TradeTable> calibrateSkull(const Image& ct, const viewer::VolumePreset& preset, const CalibrationOptions& o) {
    if (o.width < 8 || o.height < 8) throw Error("calibration size " + std::to_string(o.width) + "×" + std::to_string(o.height) + ": too small");
    Rig rig(o.width, o.height);
    rig.scene->setImage(ct, preset);
    rig.scene->resetCamera();
    rig.scene->mapper()->SetShadowModeToOff(); // no drill in the pane while planning
    const std::string device = [&] {
        rig.window->Render();
        return rendererString(rig.window);
    }();
    std::vector<std::pair<viewer::VolumeMode, std::vector<Candidate>>> modes{{viewer::VolumeMode::Composite, fvrCandidates(o.quick)}};
    if (!preset.isosurfaces.empty()) modes.push_back({viewer::VolumeMode::Isosurface, isoCandidates(o.quick)});
    std::size_t total = 0, done = 0;
    for (const auto& m : modes) total += m.second.size() + 3;
    const auto step = [&](const std::string& what) {
        if (o.progress) o.progress(double(done) / double(total), what);
        ++done;
    };
    std::vector<TradeTable> out;
    for (const auto& [mode, cands] : modes) {
        // The isosurface's reference at 0.2 mm: below that the 3D pane's isosurface changes
        // brightness as a whole (22 dB against 0.2 mm at 0.1 mm, every coarser step agreeing
        // with 0.2 mm to 40-70 dB), a VTK-side effect not yet understood.
        const bool iso = mode == viewer::VolumeMode::Isosurface;
        const double refStep = iso ? (o.quick ? 0.25 : 0.2) : (o.quick ? 0.2 : 0.1);
        TradeTable t;
        t.component = skullComponent(mode);
        t.pixels = double(o.width) * o.height;
        char src[256];
        std::snprintf(src, sizeof src, "calibrated on %s, %d×%d, %s, reference %.2f mm", device.c_str(), o.width, o.height, today().c_str(), refStep);
        t.source = src;
        rig.scene->setMode(mode);
        // The converged reference: the finest step, no jitter (refined with sub-steps for isosurfaces).
        std::map<std::string, double> refKnobs{{"sample_mm", refStep}, {"jitter", 0}, {"image_sample", 1}};
        if (iso) {
            refKnobs["refine"] = 1;
            refKnobs["substep_vox"] = 0.5;
        }
        step(std::string(t.component) + ": converged reference at " + mmLabel(refStep));
        applyKnobs(*rig.scene, refKnobs);
        double refMs = 0;
        const viewer::RgbImage ref = rig.render(&refMs);
        const char* dump = std::getenv("TREPHINE_CALIBRATION_DUMP"); // a folder: every render as PNG (for looking)
        if (dump) viewer::writePng(ref, std::string(dump) + "/" + t.component + "_reference.png");
        for (const Candidate& c : cands) {
            step(std::string(t.component) + ": " + c.label);
            applyKnobs(*rig.scene, c.knobs);
            double ms = 0;
            const viewer::RgbImage im = rig.render(&ms);
            if (dump) viewer::writePng(im, std::string(dump) + "/" + t.component + "_" + std::to_string(t.points.size()) + ".png");
            t.points.push_back({c.label, c.knobs, ms, psnr(im, ref)});
        }
        // Reduced-resolution settings lose less at more pixels: their error again at twice the
        // width and height, against a reference at that size (the governor interpolates).
        bool anyIsd = false;
        for (const Candidate& c : cands)
            if (c.knobs.count("image_sample") && c.knobs.at("image_sample") != 1) anyIsd = true;
        if (anyIsd) {
            step(std::string(t.component) + ": reduced resolutions at 4× the pixels");
            rig.window->SetSize(2 * o.width, 2 * o.height);
            applyKnobs(*rig.scene, refKnobs);
            const viewer::RgbImage ref4 = rig.render(nullptr);
            for (std::size_t i = 0; i < cands.size(); ++i) {
                const auto it = cands[i].knobs.find("image_sample");
                if (it == cands[i].knobs.end() || it->second == 1) continue;
                applyKnobs(*rig.scene, cands[i].knobs);
                t.points[i].errorDb4x = psnr(rig.render(nullptr), ref4);
            }
            rig.window->SetSize(o.width, o.height);
        }
        // The per-frame overhead: the cheapest setting at this size and at twice the width and
        // height (median of three each); cost(p) = fixed + k·p through both.
        {
            const Candidate& cheap = cands.back();
            step(std::string(t.component) + ": frame overhead (" + cheap.label + " at two sizes)");
            applyKnobs(*rig.scene, cheap.knobs);
            const auto median3 = [&] {
                double m[3];
                for (double& x : m) rig.render(&x);
                std::sort(m, m + 3);
                return m[1];
            };
            const double c1 = median3();
            rig.window->SetSize(2 * o.width, 2 * o.height);
            const double c4 = median3();
            rig.window->SetSize(o.width, o.height);
            t.fixedMs = std::clamp(c1 - (c4 - c1) / 3.0, 0.0, c1);
        }
        // The reference is the top of the front: the still view refines to it.
        t.points.push_back({mmLabel(refStep) + " (converged reference)", refKnobs, refMs, std::numeric_limits<double>::infinity()});
        out.push_back(std::move(t));
    }
    if (o.progress) o.progress(1.0, "done");
    return out;
}

struct GovernedPane::Impl {
    Rig rig;
    viewer::VolumeMode mode;
    int width, height;
    Impl(int w, int h) : rig(w, h), width(w), height(h) {}
};

GovernedPane::GovernedPane(const Image& ct, const viewer::VolumePreset& preset, viewer::VolumeMode mode, int width, int height,
                           std::vector<session::TradeTable> tables)
    : m_impl(std::make_unique<Impl>(width, height)) {
    m_impl->mode = mode;
    m_impl->rig.scene->setImage(ct, preset);
    m_impl->rig.scene->setMode(mode);
    m_impl->rig.scene->resetCamera();
    m_impl->rig.scene->mapper()->SetShadowModeToOff();
    m_governor.setTables(std::move(tables));
}

GovernedPane::~GovernedPane() = default;

viewer::VolumeScene& GovernedPane::scene() { return *m_impl->rig.scene; }
vtkRenderer* GovernedPane::renderer() { return m_impl->rig.renderer; }
vtkRenderWindow* GovernedPane::window() { return m_impl->rig.window; }

double GovernedPane::renderOnce() {
    const auto t0 = std::chrono::steady_clock::now();
    m_impl->rig.window->Render();
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void GovernedPane::azimuth(double degrees) {
    m_impl->rig.renderer->GetActiveCamera()->Azimuth(degrees);
    m_impl->rig.renderer->ResetCameraClippingRange();
}

GovernedPane::Frame GovernedPane::frame() {
    Frame f;
    const char* comp = skullComponent(m_impl->mode);
    f.choice = m_governor.next({{comp, double(m_impl->width) * m_impl->height, 1.0}});
    if (!f.choice.point.empty() && f.choice.point[0] >= 0)
        applyKnobs(*m_impl->rig.scene, m_governor.table(comp)->points[std::size_t(f.choice.point[0])].knobs);
    f.ms = renderOnce();
    m_governor.observeFrame(f.choice, f.ms);
    return f;
}

viewer::RgbImage GovernedPane::capture() { return viewer::capture(m_impl->rig.window); }

viewer::RgbImage GovernedPane::renderWith(const std::map<std::string, double>& knobs, double* ms) {
    applyKnobs(*m_impl->rig.scene, knobs);
    return m_impl->rig.render(ms);
}

std::string MachineKey::fileName() const {
    // FNV-1a of the key: stable across runs and builds of the same source.
    std::uint64_t h = 1469598103934665603ull;
    for (char ch : renderer + "\n" + build) {
        h ^= std::uint8_t(ch);
        h *= 1099511628211ull;
    }
    char b[40];
    std::snprintf(b, sizeof b, "quality-%016llx.json", static_cast<unsigned long long>(h));
    return b;
}

MachineKey currentMachine() {
    MachineKey k;
    auto w = viewer::newOffscreenWindow(8, 8);
    auto r = vtkSmartPointer<vtkRenderer>::New();
    w->AddRenderer(r);
    w->Render();
    k.renderer = rendererString(w);
#ifdef TREPHINE_VERSION
    k.build = std::string("trephine ") + TREPHINE_VERSION;
#else
    k.build = "trephine";
#endif
#if defined(__clang__)
    k.build += ", clang " __clang_version__;
#elif defined(__GNUC__)
    k.build += ", gcc " __VERSION__;
#endif
    k.build += ", built " __DATE__;
    return k;
}

namespace {
// JSON has no infinity: the converged reference's error is written as null.
nlohmann::json dbJson(double db) { return std::isfinite(db) ? nlohmann::json(db) : nlohmann::json(nullptr); }
} // namespace

std::string tablesToJson(const std::vector<TradeTable>& tables, const MachineKey& key) {
    nlohmann::json j;
    j["format"] = "trephine-quality-tables";
    j["version"] = 1;
    j["machine"] = {{"renderer", key.renderer}, {"build", key.build}};
    j["tables"] = nlohmann::json::array();
    for (const TradeTable& t : tables) {
        nlohmann::json jt{{"component", t.component}, {"pixels", t.pixels}, {"fixed_ms", t.fixedMs}, {"source", t.source}, {"converged_db", t.convergedDb}};
        jt["points"] = nlohmann::json::array();
        for (const TradePoint& p : t.points) {
            nlohmann::json jp{{"label", p.label}, {"knobs", p.knobs}, {"cost_ms", p.costMs}, {"error_db", dbJson(p.errorDb)}};
            if (!std::isnan(p.errorDb4x)) jp["error_db_4x"] = dbJson(p.errorDb4x);
            jt["points"].push_back(jp);
        }
        j["tables"].push_back(jt);
    }
    return j.dump(1) + "\n";
}

std::vector<TradeTable> tablesFromJson(const std::string& text, const std::string& where, MachineKey* key) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const std::exception& e) {
        throw Error(where + ": not JSON (" + e.what() + ")");
    }
    try {
        if (j.value("format", std::string()) != "trephine-quality-tables")
            throw Error(where + ": not a Trephine quality-table file (format is not \"trephine-quality-tables\")");
        if (j.value("version", 0) != 1) throw Error(where + ": version " + j.value("version", nlohmann::json()).dump() + " is not 1");
        if (key) {
            key->renderer = j.at("machine").at("renderer").get<std::string>();
            key->build = j.at("machine").at("build").get<std::string>();
        }
        std::vector<TradeTable> out;
        for (const auto& jt : j.at("tables")) {
            TradeTable t;
            t.component = jt.at("component").get<std::string>();
            t.pixels = jt.at("pixels").get<double>();
            t.fixedMs = jt.value("fixed_ms", 0.0);
            t.source = jt.value("source", std::string());
            t.convergedDb = jt.value("converged_db", 60.0);
            for (const auto& jp : jt.at("points")) {
                TradePoint p;
                p.label = jp.value("label", std::string());
                p.knobs = jp.at("knobs").get<std::map<std::string, double>>();
                p.costMs = jp.at("cost_ms").get<double>();
                p.errorDb = jp.at("error_db").is_null() ? std::numeric_limits<double>::infinity() : jp.at("error_db").get<double>();
                if (jp.contains("error_db_4x"))
                    p.errorDb4x = jp["error_db_4x"].is_null() ? std::numeric_limits<double>::infinity() : jp["error_db_4x"].get<double>();
                t.points.push_back(std::move(p));
            }
            session::validate(t);
            out.push_back(std::move(t));
        }
        if (out.empty()) throw Error(where + ": no tables");
        return out;
    } catch (const Error& e) {
        const std::string m = e.what();
        throw Error(m.rfind(where, 0) == 0 ? m : where + ": " + m);
    } catch (const std::exception& e) {
        throw Error(where + ": " + e.what());
    }
}

std::vector<TradeTable> shippedTables() {
    static const char* text =
#include "app/quality_defaults.inc"
        ;
    return tablesFromJson(text, "the shipped quality tables");
}

std::string configFolder() {
    if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x) return std::string(x) + "/trephine";
    if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.config/trephine";
    return ".trephine";
}

std::string saveTables(const std::vector<TradeTable>& tables, const MachineKey& key, const std::string& folder) {
    std::error_code ec;
    std::filesystem::create_directories(folder, ec);
    if (ec) throw Error("cannot create the config folder " + folder + ": " + ec.message());
    const std::string path = folder + "/" + key.fileName();
    writeTextAtomically(path, tablesToJson(tables, key));
    return path;
}

LoadedTables loadTables(const MachineKey& key, const std::string& folder, const std::function<std::vector<TradeTable>()>& calibrate) {
    LoadedTables r;
    const std::string path = folder + "/" + key.fileName();
    std::string why;
    if (std::filesystem::exists(path)) {
        try {
            std::ifstream in(path, std::ios::binary);
            std::stringstream ss;
            ss << in.rdbuf();
            MachineKey stored;
            r.tables = tablesFromJson(ss.str(), path, &stored);
            if (stored.renderer != key.renderer || stored.build != key.build) {
                why = "the cache " + path + " was measured on " + stored.renderer + " (" + stored.build + "), not this machine";
                r.tables.clear();
            } else {
                r.origin = "cache " + path;
                return r;
            }
        } catch (const Error& e) {
            why = std::string("the cache is unreadable: ") + e.what();
        }
    } else {
        why = "no measured tables for this machine yet (" + path + ")";
    }
    if (calibrate) {
        r.tables = calibrate();
        try {
            r.origin = "calibrated now, cached in " + saveTables(r.tables, key, folder);
        } catch (const Error& e) {
            r.origin = "calibrated now (not cached: " + std::string(e.what()) + ")";
        }
        r.message = why + "; calibrated";
        return r;
    }
    r.tables = shippedTables();
    r.origin = "shipped defaults";
    r.message = why + "; using the shipped defaults (run trephine calibrate)";
    return r;
}

} // namespace trephine::app
