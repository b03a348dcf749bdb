// SPDX-License-Identifier: GPL-2.0-or-later
#include "bench/rigid_bench.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkVolume.h>

#include "planning/case/patient_case.h"
#include "simulation/common/error.h"
#include "simulation/image/slice_filter.h"
#include "viewer/core/rigid_study.h"
#include "viewer/core/tool_model.h"
#include "viewer/core/vtk_image.h"

namespace trephine::bench {

using viewer::rigid::Frame;
using viewer::rigid::Scene;

namespace {

struct Dataset {
    std::string name;
    vtkSmartPointer<vtkImageData> image;
    std::vector<double> iso;
    std::array<double, 3> dir{}; ///< from the focal point (the volume's centre) toward the eye
    std::string fvrPreset = "CT-Bone";
};

struct Measure {
    double db = 0, ms = 0; ///< dB against the primary reference
    double db2 = 0;        ///< isosurfaces: dB against the stock reference
};

struct Row {
    double step = 0;
    Measure stock, plain, sub, exactStep, ours, fvr, fvrJitter; ///< plain: refined without sub-steps; sub: half-voxel sub-steps;
                                                             ///< exactStep: exact crossings in the flagged steps; ours: exact, whole ray through the bricks
};

std::array<double, 3> centreOf(vtkImageData* im) {
    double b[6];
    im->GetBounds(b);
    return {0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5])};
}

void aim(Scene& s, const Dataset& d) {
    double b[6];
    d.image->GetBounds(b);
    const double diag = std::sqrt((b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
    const auto c = centreOf(d.image);
    const double n = std::sqrt(d.dir[0] * d.dir[0] + d.dir[1] * d.dir[1] + d.dir[2] * d.dir[2]);
    const double dist = 1.9 * diag; // 30° view angle: the whole volume in view
    s.lookAt({c[0] + dist * d.dir[0] / n, c[1] + dist * d.dir[1] / n, c[2] + dist * d.dir[2] / n}, c, {0, 0, 1});
}

std::vector<std::array<double, 3>> boneColours(std::size_t n) {
    std::vector<std::array<double, 3>> c;
    for (std::size_t i = 0; i < n; ++i) c.push_back(i + 1 == n ? std::array<double, 3>{0.95, 0.91, 0.82} : std::array<double, 3>{0.9, 0.7, 0.6});
    return c;
}

Measure measure(Scene& s, const Frame& ref, int frames, Frame* keep = nullptr, const Frame* ref2 = nullptr) {
    Frame f = s.render(frames);
    Measure m{viewer::rigid::psnr(f, ref), f.ms, ref2 ? viewer::rigid::psnr(f, *ref2) : 0.0};
    if (keep) *keep = std::move(f);
    return m;
}

void setIso(Scene& s, const Dataset& d, bool stock, double step, bool subSteps = true, bool exact = true, bool wholeRay = true) {
    s.setIsosurfaces(d.iso, boneColours(d.iso.size()));
    s.useStockMapper(stock);
    s.setSampleDistance(step);
    s.mapper()->SetJitter(0.0);
    s.mapper()->SetRefinement(true);
    s.mapper()->SetRefinementIterations(4);
    s.mapper()->SetSubStepping(subSteps);
    s.mapper()->SetSubStepVoxels(0.5);
    s.mapper()->SetExactCrossings(exact);
    s.mapper()->SetBrickTraversal(wholeRay);
}

void setFvr(Scene& s, const Dataset& d, bool stock, double step, double jitter) {
    s.setComposite(d.fvrPreset);
    s.useStockMapper(stock);
    s.setSampleDistance(step);
    s.mapper()->SetJitter(jitter);
}

// Stock VTK's time to reach `db`: log-linear interpolation of its (step → dB, ms) curve; the
// finest steps first. Returns < 0 when it never reaches it.
double stockTimeAt(const std::vector<std::pair<double, Measure>>& curve, double db) {
    // curve sorted by decreasing step (coarse to fine): dB rises.
    for (std::size_t i = 0; i + 1 < curve.size(); ++i) {
        const Measure& a = curve[i].second;
        const Measure& b = curve[i + 1].second;
        if (a.db >= db) return a.ms;
        if (b.db >= db) {
            const double t = (db - a.db) / (b.db - a.db);
            return std::exp(std::log(a.ms) + t * (std::log(b.ms) - std::log(a.ms)));
        }
    }
    return -1;
}

void writeSvg(const std::string& path, const std::vector<std::pair<std::string, std::vector<Row>>>& all,
              const std::string& device) {
    const int panelW = 360, H = 330, left = 50, top = 40, plotW = 280, plotH = 230;
    const int W = panelW * int(all.size()) + 20;
    std::ofstream s(path);
    if (!s) throw Error("cannot write " + path);
    s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
      << "' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n";
    s << "<text x='10' y='18' font-size='14'>Rigid rendering: PSNR vs sample distance (" << device << ")</text>\n";
    const char* colours[7] = {"#c0392b", "#e59866", "#85c1e9", "#5dade2", "#2471a3", "#7d3c98", "#229954"};
    const char* labels[7] = {"stock VTK isosurface", "refined, no sub-steps", "refined + half-voxel sub-steps",
                             "exact crossings per step", "exact, whole ray (ours)", "FVR", "FVR + jitter"};
    for (std::size_t p = 0; p < all.size(); ++p) {
        const int x0 = 10 + int(p) * panelW + left, y0 = top;
        const auto& rows = all[p].second;
        double lo = 1e9, hi = -1e9;
        for (const Row& r : rows)
            for (const Measure* m : {&r.stock, &r.plain, &r.sub, &r.exactStep, &r.ours, &r.fvr, &r.fvrJitter})
                if (std::isfinite(m->db)) lo = std::min(lo, m->db), hi = std::max(hi, m->db);
        lo = std::floor(lo / 5) * 5, hi = std::ceil(hi / 5) * 5 + 1e-9;
        const double smin = rows.front().step, smax = rows.back().step;
        auto X = [&](double st) { return x0 + plotW * (std::log2(st) - std::log2(smin)) / (std::log2(smax) - std::log2(smin)); };
        auto Y = [&](double db) { return y0 + plotH * (1 - (std::min(db, hi) - lo) / (hi - lo)); };
        s << "<text x='" << x0 << "' y='" << y0 - 6 << "'>" << all[p].first << "</text>\n";
        s << "<rect x='" << x0 << "' y='" << y0 << "' width='" << plotW << "' height='" << plotH << "' fill='none' stroke='#888'/>\n";
        for (double db = lo; db <= hi; db += 5)
            s << "<text x='" << x0 - 30 << "' y='" << Y(db) + 4 << "'>" << int(db) << "</text>\n";
        for (const Row& r : rows)
            s << "<text x='" << X(r.step) - 10 << "' y='" << y0 + plotH + 16 << "'>" << r.step << "</text>\n";
        s << "<text x='" << x0 + plotW / 2 - 60 << "' y='" << y0 + plotH + 32 << "'>sample distance (mm)</text>\n";
        for (int k = 0; k < 7; ++k) {
            s << "<polyline fill='none' stroke-width='2' stroke='" << colours[k] << "' points='";
            for (const Row& r : rows) {
                const Measure& m = k == 0 ? r.stock : k == 1 ? r.plain : k == 2 ? r.sub : k == 3 ? r.exactStep : k == 4 ? r.ours : k == 5 ? r.fvr : r.fvrJitter;
                s << X(r.step) << "," << Y(m.db) << " ";
            }
            s << "'/>\n";
            if (p == 0)
                s << "<text x='" << x0 + 8 << "' y='" << y0 + plotH - 74 + 14 * k << "' fill='" << colours[k] << "'>"
                  << labels[k] << "</text>\n";
        }
    }
    s << "</svg>\n";
}

} // namespace

int runRigidStudy(const RigidStudyOptions& opt, std::ostream& out) {
    std::vector<Dataset> sets;
    if (!opt.caseDir.empty()) {
        const PatientCase pc = PatientCase::open(opt.caseDir);
        sets.push_back({"default CT (iso 400 HU)", viewer::toVtkImage(pc.ct()), {400}, {-0.45, -0.85, 0.35}});
    }
    if (opt.analytic) {
        sets.push_back({"rippled sphere (r 50 mm)", viewer::rigid::sphereVolume(128, 50, {63.5, 63.5, 63.5}, 0.5),
                        {400}, {-0.4, -1.0, 0.45}});
        sets.push_back({"Menger sponge (level 3)", viewer::rigid::mengerVolume(3, 5), {0}, {0.8, -1.0, 0.7}});
    }
    if (sets.empty()) throw Error("bench rigid: nothing to measure (give --case DIR or keep the analytic volumes)");
    if (!opt.images.empty()) std::filesystem::create_directories(opt.images);

    std::string device = "VTK GPU ray caster";
    std::ostringstream csv;
    csv << "dataset,step_mm,stock_db,stock_db_vs_stock_ref,stock_ms,refined_db,refined_db_vs_stock_ref,refined_ms,"
           "refined_sub_db,refined_sub_db_vs_stock_ref,refined_sub_ms,exact_step_db,exact_step_db_vs_stock_ref,exact_step_ms,"
           "whole_ray_db,whole_ray_db_vs_stock_ref,whole_ray_ms,fvr_db,fvr_ms,"
           "fvr_jitter_db,fvr_jitter_ms\n";
    std::vector<std::pair<std::string, std::vector<Row>>> all;
    std::vector<std::string> summaries;

    Scene s(opt.size, opt.size); // one window for the whole study
    for (const Dataset& d : sets) {
        if (opt.staircaseOnly) break;
        s.setInput(d.image);
        aim(s, d);
        if (all.empty()) {
            s.render(0);
            const char* r = s.window()->ReportCapabilities();
            if (r) {
                const std::string caps(r);
                const auto p = caps.find("OpenGL renderer string:");
                if (p != std::string::npos) device = caps.substr(p + 24, caps.find('\n', p) - p - 24);
            }
            out << "Rigid rendering study, " << opt.size << "x" << opt.size << ", renderer: " << device << "\n"
                << "PSNR (dB): isosurfaces against the converged surface (dB: our refined march at a " << opt.isoReferenceStep
                << " mm step with half-voxel sub-steps, no exact crossings: converged on the trilinear isosurface, shaded on it;"
                << " not finer on llvmpipe, whose 65,535-iteration loop budget per fragment ends its longest rays early)"
                << " and against VTK's stock isosurface at " << opt.referenceStep << " mm (dB*); FVR at " << opt.referenceStep << " mm"
                << " against stock FVR without jitter. ms/frame: median of " << opt.frames << ".\n";
        }
        // Isosurface references at the reference step: converged (our refined surface with
        // sub-steps: the exact trilinear isosurface, shaded on it) and VTK's own.
        // The reference: a plain refined march at the reference step (no exact crossings: it does not
        // grade them against themselves). A 0.05-voxel sub-step march was tried as the reference and
        // capped every method at 34.6 dB on the CT, even at 0.25 mm: it is the odd one out there.
        setIso(s, d, false, opt.isoReferenceStep, true, false);
        const Frame refIso = s.render(1);
        setIso(s, d, true, opt.referenceStep);
        const Frame refStock = s.render(1);
        const double agreement = viewer::rigid::psnr(refStock, refIso);
        if (!opt.images.empty()) {
            const std::string base = opt.images + "/" + std::string(1, char('a' + all.size()));
            viewer::rigid::writePng(refIso, base + "_reference_iso.png");
            viewer::rigid::writePng(refStock, base + "_reference_stock_iso.png");
        }
        setFvr(s, d, true, opt.referenceStep, 0.0);
        const Frame refFvr = s.render(1);
        out << "\n== " << d.name << " (" << d.image->GetDimensions()[0] << "x" << d.image->GetDimensions()[1] << "x"
            << d.image->GetDimensions()[2] << " voxels; references " << refIso.ms << " / " << refStock.ms << " / "
            << refFvr.ms << " ms; the two isosurface references agree to " << agreement << " dB) ==\n";
        char line[512];
        std::snprintf(line, sizeof line, "%7s | %-22s | %-22s | %-22s | %-22s | %-22s | %-14s | %-14s\n", "step mm",
                      "stock iso dB/dB* ms", "refined dB/dB* ms", "refined+sub dB/dB* ms", "exact/step dB/dB* ms",
                      "whole ray dB/dB* ms", "FVR dB ms", "FVR+jit dB ms");
        out << line;
        std::vector<Row> rows;
        std::vector<double> steps = opt.steps;
        std::sort(steps.begin(), steps.end());
        for (double step : steps) {
            Row r;
            r.step = step;
            Frame keepStock, keepOurs;
            setIso(s, d, true, step);
            r.stock = measure(s, refIso, opt.frames, &keepStock, &refStock);
            setIso(s, d, false, step, false);
            r.plain = measure(s, refIso, opt.frames, nullptr, &refStock);
            setIso(s, d, false, step, true, false);
            r.sub = measure(s, refIso, opt.frames, nullptr, &refStock);
            setIso(s, d, false, step, true, true, false);
            r.exactStep = measure(s, refIso, opt.frames, nullptr, &refStock);
            setIso(s, d, false, step);
            r.ours = measure(s, refIso, opt.frames, &keepOurs, &refStock);
            setFvr(s, d, false, step, 0.0);
            r.fvr = measure(s, refFvr, opt.frames);
            setFvr(s, d, false, step, 1.0);
            r.fvrJitter = measure(s, refFvr, opt.frames);
            std::snprintf(line, sizeof line,
                          "%7.2f | %5.1f/%5.1f %7.0f    | %5.1f/%5.1f %7.0f    | %5.1f/%5.1f %7.0f    | %5.1f/%5.1f %7.0f    | %5.1f/%5.1f %7.0f    | %5.1f %7.0f  | %5.1f %7.0f\n",
                          step, r.stock.db, r.stock.db2, r.stock.ms, r.plain.db, r.plain.db2, r.plain.ms, r.sub.db, r.sub.db2,
                          r.sub.ms, r.exactStep.db, r.exactStep.db2, r.exactStep.ms, r.ours.db, r.ours.db2, r.ours.ms, r.fvr.db, r.fvr.ms,
                          r.fvrJitter.db, r.fvrJitter.ms);
            out << line << std::flush;
            csv << '"' << d.name << "\"," << step;
            for (const Measure* m : {&r.stock, &r.plain, &r.sub, &r.exactStep, &r.ours}) csv << ',' << m->db << ',' << m->db2 << ',' << m->ms;
            csv << ',' << r.fvr.db << ',' << r.fvr.ms << ',' << r.fvrJitter.db << ',' << r.fvrJitter.ms << "\n";
            if (!opt.images.empty() && std::abs(step - 2.0) < 1e-9) {
                const std::string base = opt.images + "/" + std::string(1, char('a' + all.size()));
                viewer::rigid::writePng(keepStock, base + "_stock_iso_2mm.png");
                viewer::rigid::writePng(keepOurs, base + "_refined_iso_2mm.png");
            }
            rows.push_back(r);
        }
        // Refinement iterations and sub-step lengths at 2 mm (the per-step march's knobs).
        if (opt.sweeps) {
        out << "refinement iterations at 2 mm (dB / ms):";
        for (int it : {-1, 0, 1, 2, 4, 8}) {
            setIso(s, d, false, 2.0, true, false); // iterations refine the sub-steps' crossings
            s.mapper()->SetRefinementIterations(it);
            const Measure m = measure(s, refIso, opt.frames);
            std::snprintf(line, sizeof line, "  %s %.1f / %.0f", it < 0 ? "none" : std::to_string(it).c_str(), m.db, m.ms);
            out << line;
        }
        out << "\n" << "sub-step length at 2 mm (voxels: dB / ms):";
        for (double sub : {0.0, 2.0, 1.0, 0.5, 0.25}) {
            setIso(s, d, false, 2.0, sub > 0, false);
            if (sub > 0) s.mapper()->SetSubStepVoxels(sub);
            const Measure m = measure(s, refIso, opt.frames);
            std::snprintf(line, sizeof line, "  %s %.1f / %.0f", sub > 0 ? std::to_string(sub).substr(0, 4).c_str() : "off", m.db, m.ms);
            out << line;
        }
        out << "\n";
        }
        // Speed-up at equal quality: stock VTK's time to reach our 2 mm PSNR, over our 2 mm time.
        const auto at2 = std::find_if(rows.begin(), rows.end(), [](const Row& r) { return std::abs(r.step - 2.0) < 1e-9; });
        if (at2 != rows.end()) {
            // Against either reference: stock VTK's (step → dB, ms) curve, coarse to fine, going
            // finer while it has not caught up.
            std::vector<std::pair<double, Measure>> curve;
            for (auto it = rows.rbegin(); it != rows.rend(); ++it) curve.emplace_back(it->step, it->stock);
            auto withDb2 = [](std::vector<std::pair<double, Measure>> c) {
                for (auto& [st, m] : c) m.db = m.db2;
                return c;
            };
            double t = stockTimeAt(curve, at2->ours.db), t2 = stockTimeAt(withDb2(curve), at2->ours.db2);
            for (double finer : {0.125, 0.1, 0.075}) {
                if (t > 0 && t2 > 0) break;
                setIso(s, d, true, finer);
                curve.emplace_back(finer, measure(s, refIso, opt.frames, nullptr, &refStock));
                std::snprintf(line, sizeof line, "stock iso at %.3f mm: %.1f / %.1f dB, %.0f ms\n", finer, curve.back().second.db,
                              curve.back().second.db2, curve.back().second.ms);
                out << line;
                t = stockTimeAt(curve, at2->ours.db);
                t2 = stockTimeAt(withDb2(curve), at2->ours.db2);
            }
            const double finest = curve.back().second.ms;
            char vsStock[160];
            if (t2 > 0)
                std::snprintf(vsStock, sizeof vsStock, "%.1f against VTK's own reference", t2 / at2->ours.ms);
            else
                std::snprintf(vsStock, sizeof vsStock, "> %.1f against VTK's own reference", finest / at2->ours.ms);
            if (t > 0)
                std::snprintf(line, sizeof line,
                              "speedup at equal quality: %.1f (%s: stock VTK needs %.0f ms for the %.1f dB our refined isosurface reaches at 2 mm in %.0f ms; %s)",
                              t / at2->ours.ms, d.name.c_str(), t, at2->ours.db, at2->ours.ms, vsStock);
            else
                std::snprintf(line, sizeof line,
                              "speedup at equal quality: > %.1f (%s: stock VTK stays below the %.1f dB of our 2 mm surface even at %.2f mm, %.0f ms; %s)",
                              finest / at2->ours.ms, d.name.c_str(), at2->ours.db, curve.back().first, finest, vsStock);
            summaries.push_back(line);
            out << line << "\n";
        }
        // The whole ray's profile: the same frame with an isovalue above the data (every brick
        // passed in one step: the brick walk and VTK's frame alone), as drawn, and stock VTK's
        // march at 2 mm for scale.
        {
            double range[2];
            d.image->GetScalarRange(range);
            Dataset empty = d;
            empty.iso = {range[1] + 1};
            setIso(s, empty, false, 2.0);
            const double skipped = s.render(opt.frames).ms;
            setIso(s, d, false, 2.0);
            const double drawn = s.render(opt.frames).ms;
            setIso(s, empty, true, 2.0);
            const double stockEmpty = s.render(opt.frames).ms;
            std::snprintf(line, sizeof line,
                          "whole-ray profile (ms/frame): bricks only (isovalue above the data) %.0f, as drawn %.0f (cells and shading %.0f); "
                          "stock VTK's 2 mm march through the same empty volume %.0f\n",
                          skipped, drawn, drawn - skipped, stockEmpty);
            out << line;
        }
        // Shadows from the drill: cost at 2 mm, refined isosurface and FVR.
        {
            setIso(s, d, false, 2.0);
            const Frame f = s.render(1);
            const int cx = f.width / 2, cy = f.height / 2;
            const float z = f.depth[std::size_t(cy) * std::size_t(f.width) + std::size_t(cx)];
            if (z < 1.0f) {
                s.renderer()->SetDisplayPoint(cx, cy, z);
                s.renderer()->DisplayToWorld();
                const double* w = s.renderer()->GetWorldPoint();
                double eye[3];
                s.renderer()->GetActiveCamera()->GetPosition(eye);
                double v[3] = {eye[0] - w[0] / w[3], eye[1] - w[1] / w[3], eye[2] - w[2] / w[3]};
                const double vn = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
                for (double& x : v) x /= vn;
                // Tool axis toward the eye, tip 6 mm off the surface.
                auto pm = vtkSmartPointer<vtkPolyDataMapper>::New();
                pm->SetInputData(viewer::drillPolyData(viewer::standardBurrs()[3]));
                auto drill = vtkSmartPointer<vtkActor>::New();
                drill->SetMapper(pm);
                auto mat = vtkSmartPointer<vtkMatrix4x4>::New();
                double ax[3] = {v[0], v[1], v[2]}, up[3] = {0, 0, 1};
                double ux[3] = {up[1] * ax[2] - up[2] * ax[1], up[2] * ax[0] - up[0] * ax[2], up[0] * ax[1] - up[1] * ax[0]};
                const double un = std::sqrt(ux[0] * ux[0] + ux[1] * ux[1] + ux[2] * ux[2]);
                for (double& x : ux) x /= un;
                const double uy[3] = {ax[1] * ux[2] - ax[2] * ux[1], ax[2] * ux[0] - ax[0] * ux[2], ax[0] * ux[1] - ax[1] * ux[0]};
                for (int r = 0; r < 3; ++r) {
                    mat->SetElement(r, 0, ux[r]);
                    mat->SetElement(r, 1, uy[r]);
                    mat->SetElement(r, 2, ax[r]);
                    mat->SetElement(r, 3, w[r] / w[3] + 6.0 * ax[r]);
                }
                drill->SetUserMatrix(mat);
                s.renderer()->AddActor(drill);
                s.mapper()->AddShadowCaster(drill);
                out << "drill shadow at 2 mm (ms/frame):";
                for (const bool iso : {true, false}) {
                    if (iso) setIso(s, d, false, 2.0);
                    else setFvr(s, d, false, 2.0, 1.0);
                    double ms[3];
                    for (int mode = 0; mode < 3; ++mode) {
                        s.mapper()->SetShadowMode(mode);
                        Frame g = s.render(opt.frames);
                        ms[mode] = g.ms;
                        if (!opt.images.empty() && mode == 2 && all.empty())
                            viewer::rigid::writePng(g, opt.images + "/a_drill_shadow_soft_" + (iso ? "iso" : "fvr") + ".png");
                    }
                    std::snprintf(line, sizeof line, "  %s none %.0f, hard %.0f, soft %.0f", iso ? "refined iso:" : "FVR+jitter:",
                                  ms[0], ms[1], ms[2]);
                    out << line;
                }
                out << "\n";
                s.mapper()->SetShadowModeToOff();
                s.mapper()->RemoveAllShadowCasters();
                s.renderer()->RemoveActor(drill);
            }
        }
        all.emplace_back(d.name, std::move(rows));
    }

    // The slice staircase: the default CT from above the vertex (the trainer's view of the
    // calvarium, whose surface lies nearly along the 1.5 mm slices), as scanned and refined
    // across slices; the staircase measure is the part of the shading's residual locked to the
    // scanned slices' phase (viewer::rigid::sliceLockedEnergy): rings and steps recur at the same
    // height between two slices, sutures and texture do not. (The woodgrain energy used before
    // counted all fine detail and barely told the filters apart.)
    if (!opt.caseDir.empty() && opt.staircase) {
        if (opt.staircaseOnly) out << "Slice staircase study, " << opt.size << "x" << opt.size << " (bench_rigid --staircase-only)\n";
        const PatientCase pc = PatientCase::open(opt.caseDir);
        const Image& ct = pc.ct();
        const int factor = sliceRefinementFactor(ct.geometry());
        struct Variant {
            std::string name;
            vtkSmartPointer<vtkImageData> image;
        };
        const std::string fx = std::to_string(factor);
        std::vector<Variant> variants = {{"as scanned (trilinear)", viewer::toVtkImage(ct)},
                                         {"Catmull-Rom x" + fx, viewer::toVtkImage(refineSlices(ct, factor, SliceKernel::CatmullRom))},
                                         {"B-spline x" + fx, viewer::toVtkImage(refineSlices(ct, factor, SliceKernel::BSpline))},
                                         {"shape-based x" + fx, viewer::toVtkImage(refineSlices(ct, factor, SliceKernel::ShapeBased, 400.0))}};
        out << "\n== slice staircase: default CT from above the vertex (" << ct.geometry().spacing.z << " mm slices, "
            << ct.geometry().spacing.x << " mm pixels; refined " << factor << "x across slices; exact whole ray) ==\n"
            << "staircase: the luminance residual locked to the scanned slices' phase (sliceLockedEnergy; all residual = woodgrain-like, for scale)\n"
            << "filter                     | slice-locked (x less) | all residual | ms/frame (+%) | dB vs its own converged reference\n";
        double base = 0, baseMs = 0;
        char line[512];
        const double dz = ct.geometry().spacing.z; // the scanned slices, whatever the variant's spacing
        for (std::size_t v = 0; v < variants.size(); ++v) {
            Dataset d{variants[v].name, variants[v].image, {400}, {0.0, -0.45, 1.0}};
            s.setInput(d.image);
            aim(s, d);
            s.renderer()->GetActiveCamera()->Zoom(1.8); // the calvarium fills the view
            s.renderer()->ResetCameraClippingRange();
            setIso(s, d, false, opt.isoReferenceStep, true, false);
            const Frame ref = s.render(1);
            setIso(s, d, false, 1.0);
            const Frame f = s.render(opt.frames);
            double all = 0;
            const double locked = viewer::rigid::sliceLockedEnergy(f, s.renderer(), dz, &all);
            if (v == 0) base = locked, baseMs = f.ms;
            std::snprintf(line, sizeof line, "%-26s | %8.4f (%5.1fx)     | %8.3f     | %6.0f (%+4.0f %%) | %.1f\n", d.name.c_str(), locked,
                          base / std::max(1e-12, locked), all, f.ms, 100.0 * (f.ms - baseMs) / baseMs, viewer::rigid::psnr(f, ref));
            out << line << std::flush;
            if (!opt.images.empty()) viewer::rigid::writePng(f, opt.images + "/staircase_" + std::to_string(v) + ".png");
            if (variants[v].name.rfind("B-spline", 0) == 0 || variants[v].name.rfind("shape-based", 0) == 0) {
                std::snprintf(line, sizeof line, "slice staircase (default CT, top view): %.1fx less with %s, %+.0f %% frame time",
                              base / std::max(1e-12, locked), variants[v].name.c_str(), 100.0 * (f.ms - baseMs) / baseMs);
                summaries.push_back(line);
            }
        }
    }

    // Sub-box update against a full upload, on the first (largest) volume.
    if (!opt.staircaseOnly) {
        const Dataset& d = sets.front();
        s.setInput(d.image);
        aim(s, d);
        setIso(s, d, false, 1.0);
        s.render(0);
        int dims[3];
        d.image->GetDimensions(dims);
        std::vector<double> sub, full;
        for (int i = 0; i < 20; ++i) {
            const int x0 = (dims[0] - 32) / 2 + (i % 5), y0 = (dims[1] - 32) / 2, z0 = (dims[2] - 32) / 2;
            const int e[6] = {x0, x0 + 31, y0, y0 + 31, z0, z0 + 31};
            s.window()->MakeCurrent();
            s.window()->WaitForCompletion();
            auto t0 = std::chrono::steady_clock::now();
            if (!s.mapper()->UpdateSubExtent(s.renderer(), e)) throw Error("bench rigid: the sub-box upload was refused");
            s.window()->WaitForCompletion();
            sub.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
            const int whole[6] = {0, dims[0] - 1, 0, dims[1] - 1, 0, dims[2] - 1};
            t0 = std::chrono::steady_clock::now();
            s.mapper()->UpdateSubExtent(s.renderer(), whole); // every voxel through the same path
            s.window()->WaitForCompletion();
            full.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        }
        std::sort(sub.begin(), sub.end());
        std::sort(full.begin(), full.end());
        char line[512];
        std::snprintf(line, sizeof line, "sub-box update (%s): 32^3 box %.3f ms vs the whole volume %.1f ms (%dx%dx%d, same glTexSubImage3D path, brick grid included), %.0fx faster",
                      d.name.c_str(), sub[sub.size() / 2], full[full.size() / 2], dims[0], dims[1], dims[2],
                      full[full.size() / 2] / std::max(1e-6, sub[sub.size() / 2]));
        out << "\n" << line << "\n";
        summaries.push_back(line);
    }
    if (!opt.csv.empty()) {
        std::ofstream f(opt.csv);
        if (!f) throw Error("cannot write " + opt.csv);
        f << csv.str();
    }
    if (!opt.svg.empty()) writeSvg(opt.svg, all, device);
    // The summary: every dataset's line, the sub-box line, and last the first dataset's (the
    // default CT when given) speed-up at equal quality.
    out << "\n";
    for (const std::string& l : summaries) out << l << "\n";
    for (const std::string& l : summaries)
        if (l.rfind("speedup at equal quality", 0) == 0) {
            out << l << "\n";
            break;
        }
    return 0;
}

} // namespace trephine::bench
