// SPDX-License-Identifier: GPL-2.0-or-later
#include "bench/governor_bench.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <ostream>
#include <sstream>

#include <vtkCamera.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>

#include "app/cli.h"
#include "app/quality_calibration.h"
#include "planning/case/patient_case.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "viewer/core/offscreen.h"
#include "viewer/core/volume_preset.h"

namespace trephine::bench {

namespace {

// PSNR of the mean squared error over several frames.
double meanDb(const std::vector<double>& db) {
    if (db.empty()) return 0;
    double mse = 0;
    for (double d : db) mse += std::isfinite(d) ? std::pow(10.0, -d / 10.0) : 0.0;
    mse /= double(db.size());
    return mse > 0 ? -10.0 * std::log10(mse) : std::numeric_limits<double>::infinity();
}

double mean(const std::vector<double>& v, std::size_t from = 0) {
    double s = 0;
    std::size_t n = 0;
    for (std::size_t i = from; i < v.size(); ++i, ++n) s += v[i];
    return n ? s / double(n) : 0.0;
}

struct Row {
    double budget;
    std::string govSetting;
    double govMs, govDb;
    std::string fixedSetting;
    double fixedMs, fixedDb;
    std::string oracleSetting; ///< the best of every table setting, interpolated ones too (measured here)
    double oracleMs, oracleDb;
    double vtkMs, vtkDb, vtkImageSample;
};

std::string fmtDb(double db) {
    char b[32];
    if (std::isfinite(db)) std::snprintf(b, sizeof b, "%.1f", db);
    else std::snprintf(b, sizeof b, "ref");
    return b;
}

void writeSvg(const std::string& path, const std::vector<Row>& rows, const std::vector<std::pair<double, double>>& fixed,
              const std::string& title) {
    const double W = 640, H = 420, L = 60, R = 20, T = 40, B = 50;
    double xmin = 1e9, xmax = 0, ymin = 1e9, ymax = 0;
    const auto take = [&](double x, double y) {
        if (!(x > 0) || !std::isfinite(y)) return;
        xmin = std::min(xmin, x), xmax = std::max(xmax, x), ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    };
    for (const auto& [x, y] : fixed) take(x, y);
    for (const Row& r : rows) take(r.govMs, r.govDb), take(r.vtkMs, r.vtkDb), take(r.budget, ymin);
    if (xmax <= xmin) return;
    xmin *= 0.8, xmax *= 1.25, ymin -= 2, ymax += 2;
    const auto X = [&](double x) { return L + (W - L - R) * (std::log(x) - std::log(xmin)) / (std::log(xmax) - std::log(xmin)); };
    const auto Y = [&](double y) { return H - B - (H - T - B) * (std::min(y, ymax) - ymin) / (ymax - ymin); };
    std::ostringstream s;
    s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' font-family='sans-serif' font-size='11'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n<text x='10' y='18' font-size='13'>" << title << "</text>\n"
      << "<line x1='" << L << "' y1='" << H - B << "' x2='" << W - R << "' y2='" << H - B << "' stroke='black'/>\n"
      << "<line x1='" << L << "' y1='" << T << "' x2='" << L << "' y2='" << H - B << "' stroke='black'/>\n"
      << "<text x='" << (W / 2) << "' y='" << H - 12 << "' text-anchor='middle'>achieved frame time (ms, log)</text>\n"
      << "<text x='14' y='" << H / 2 << "' transform='rotate(-90 14 " << H / 2 << ")' text-anchor='middle'>PSNR vs converged (dB)</text>\n";
    for (double x = std::pow(10.0, std::floor(std::log10(xmin))); x <= xmax; x *= 10)
        for (double m : {1.0, 2.0, 5.0})
            if (x * m >= xmin && x * m <= xmax)
                s << "<text x='" << X(x * m) << "' y='" << H - B + 14 << "' text-anchor='middle'>" << x * m << "</text>\n";
    for (double y = std::ceil(ymin / 5) * 5; y <= ymax; y += 5)
        s << "<text x='" << L - 6 << "' y='" << Y(y) + 4 << "' text-anchor='end'>" << y << "</text>\n";
    for (const auto& [x, y] : fixed) s << "<circle cx='" << X(x) << "' cy='" << Y(y) << "' r='3' fill='#999'/>\n";
    for (const Row& r : rows) {
        s << "<line x1='" << X(r.budget) << "' y1='" << T << "' x2='" << X(r.budget) << "' y2='" << H - B
          << "' stroke='#c33' stroke-dasharray='3,3'/>\n";
        s << "<circle cx='" << X(r.govMs) << "' cy='" << Y(r.govDb) << "' r='5' fill='#c33'/>\n";
        if (r.vtkMs > 0) s << "<rect x='" << X(r.vtkMs) - 4 << "' y='" << Y(r.vtkDb) - 4 << "' width='8' height='8' fill='#36c'/>\n";
    }
    s << "<circle cx='" << W - 190 << "' cy='" << T + 6 << "' r='3' fill='#999'/><text x='" << W - 182 << "' y='" << T + 10 << "'>fixed settings</text>\n"
      << "<circle cx='" << W - 190 << "' cy='" << T + 22 << "' r='5' fill='#c33'/><text x='" << W - 182 << "' y='" << T + 26
      << "'>governor (dashed: its budget)</text>\n"
      << "<rect x='" << W - 194 << "' y='" << T + 34 << "' width='8' height='8' fill='#36c'/><text x='" << W - 182 << "' y='" << T + 42
      << "'>VTK AutoAdjustSampleDistances</text>\n</svg>\n";
    writeTextAtomically(path, s.str());
}

} // namespace

int runGovernorBench(const GovernorBenchOptions& o, std::ostream& out) {
    if (!viewer::haveOffscreenGL()) throw Error("bench governor: " + viewer::noOffscreenGLReason());
    if (o.frames < 3) throw Error("--frames " + std::to_string(o.frames) + ": at least 3");
    PatientCase c = PatientCase::open(o.caseFolder);
    const viewer::VolumePreset preset = viewer::builtinPreset("CT-Bone");
    const viewer::VolumeMode mode = o.iso ? viewer::VolumeMode::Isosurface : viewer::VolumeMode::Composite;
    std::vector<session::TradeTable> tables;
    if (!o.tablesJson.empty()) {
        std::ifstream in(o.tablesJson, std::ios::binary);
        if (!in) throw Error(o.tablesJson + ": cannot open");
        std::stringstream ss;
        ss << in.rdbuf();
        tables = app::tablesFromJson(ss.str(), o.tablesJson);
    } else {
        app::CalibrationOptions co;
        co.quick = o.quickCalibration;
        co.progress = app::stderrProgress();
        tables = app::calibrateSkull(c.ct(), preset, co);
    }
    const char* comp = app::skullComponent(mode);
    app::GovernedPane pane(c.ct(), preset, mode, o.width, o.height, tables);
    session::QualityGovernor& g = pane.governor();
    if (!g.table(comp)) throw Error(std::string("the tables have no ") + comp + " table");
    const session::TradeTable table = *g.table(comp); // a copy: setTables below replaces the governor's
    const session::TradeTable* tab = &table;
    const auto pose = [&](int f) {
        pane.scene().resetCamera();
        pane.azimuth(3.0 * (f + 1));
    };
    // The error where the time is taken too: the path's second half (the feedback has settled).
    const std::vector<int> errorFrames{o.frames / 2, (3 * o.frames) / 4, o.frames - 1};
    // The converged reference at each pose where the error is measured.
    const auto front = session::paretoFront(*tab);
    const session::TradePoint& top = tab->points[std::size_t(front.back())];
    std::map<int, viewer::RgbImage> refs;
    for (int f : errorFrames) {
        pose(f);
        refs[f] = pane.renderWith(top.knobs, nullptr);
    }
    // Every fixed setting at those poses: mean time (second render) and error.
    struct Fixed {
        std::string label;
        double ms, db;
        bool measured; ///< a calibrated setting (not one the governor interpolated between them)
    };
    std::vector<Fixed> fixed;
    for (const session::TradePoint& p : tab->points) {
        std::vector<double> ms, db;
        for (int f : errorFrames) {
            pose(f);
            double t = 0;
            const viewer::RgbImage im = pane.renderWith(p.knobs, &t);
            ms.push_back(t);
            db.push_back(app::psnr(im, refs[f]));
        }
        fixed.push_back({p.label, mean(ms), std::min(meanDb(db), tab->convergedDb), p.knobs.count("interpolated") == 0});
    }
    char head[512];
    std::snprintf(head, sizeof head, "Quality governor vs fixed settings vs VTK AutoAdjustSampleDistances: %s, %dx%d, %d-frame camera path (3° per frame), "
                  "error at frames %d/%d/%d against the converged reference (%s)",
                  comp, o.width, o.height, o.frames, errorFrames[0], errorFrames[1], errorFrames[2], top.label.c_str());
    out << head << "\n" << "tables: " << tab->source << "\n\nfixed settings at the error poses (ms/frame, dB):\n";
    for (const Fixed& f : fixed) {
        char b[160];
        std::snprintf(b, sizeof b, "  %-44s %9.1f ms %7s dB\n", f.label.c_str(), f.ms, fmtDb(f.db).c_str());
        out << b;
    }
    std::vector<Row> rows;
    for (double budget : o.budgetsMs) {
        Row r{};
        r.budget = budget;
        // The governor, fresh (no feedback history), the camera moving every frame.
        g.setTables(tables);
        g.resetFeedback();
        g.setBudgetMs(budget);
        std::vector<double> ms, db;
        app::GovernedPane::Frame fr;
        for (int f = 0; f < o.frames; ++f) {
            pose(f);
            g.interacted();
            fr = pane.frame();
            ms.push_back(fr.ms);
            if (refs.count(f)) db.push_back(app::psnr(pane.capture(), refs[f]));
        }
        r.govSetting = tab->points[std::size_t(fr.choice.point[0])].label;
        r.govMs = mean(ms, std::size_t(o.frames / 2));
        r.govDb = std::min(meanDb(db), tab->convergedDb);
        // The best fixed setting that meets the budget (its time measured here, not predicted):
        // among the calibrated settings (what a fixed choice is), and, as an oracle that knows
        // every setting's time in advance, among all the governor's settings.
        const auto bestOf = [&](bool measuredOnly, std::string& setting, double& bms, double& bdb) {
            bms = 0;
            bdb = -1;
            for (const Fixed& f : fixed)
                if ((f.measured || !measuredOnly) && f.ms <= budget && (f.db > bdb || (f.db == bdb && f.ms < bms))) {
                    setting = f.label;
                    bms = f.ms;
                    bdb = f.db;
                }
            if (bdb < 0) setting = "(none meets it)";
        };
        bestOf(true, r.fixedSetting, r.fixedMs, r.fixedDb);
        bestOf(false, r.oracleSetting, r.oracleMs, r.oracleDb);
        // VTK's own: AutoAdjustSampleDistances with the window's desired update rate, from the
        // finest fixed setting's knobs (it adjusts the image sample distance by measured time).
        viewer::RigidVolumeMapper* m = pane.scene().mapper();
        app::applyKnobs(pane.scene(), tab->points[std::size_t(front.front())].knobs);
        m->SetAutoAdjustSampleDistances(true);
        pane.window()->SetDesiredUpdateRate(1000.0 / budget);
        ms.clear();
        db.clear();
        for (int f = 0; f < o.frames; ++f) {
            pose(f);
            ms.push_back(pane.renderOnce());
            if (refs.count(f)) db.push_back(app::psnr(pane.capture(), refs[f]));
        }
        r.vtkMs = mean(ms, std::size_t(o.frames / 2));
        r.vtkDb = std::min(meanDb(db), tab->convergedDb);
        r.vtkImageSample = m->GetImageSampleDistance();
        m->SetAutoAdjustSampleDistances(false);
        pane.window()->SetDesiredUpdateRate(0.0001);
        rows.push_back(r);
    }
    out << "\nbudget ms | governor: setting, achieved ms, dB | best calibrated setting meeting the budget: setting, ms, dB | VTK auto-adjust: ms, dB | "
           "governor − fixed dB | oracle (every table setting, interpolated too, timed in advance): setting, ms, dB\n";
    bool geFixed = true, geVtk = true;
    for (const Row& r : rows) {
        char b[512];
        std::snprintf(b, sizeof b, "%9.0f | %-34s %7.1f %6s | %-34s %7.1f %6s | %7.1f %6s | %+5.1f | %s %.1f %s\n", r.budget, r.govSetting.c_str(), r.govMs,
                      fmtDb(r.govDb).c_str(), r.fixedSetting.c_str(), r.fixedMs, r.fixedDb < 0 ? "-" : fmtDb(r.fixedDb).c_str(), r.vtkMs,
                      fmtDb(r.vtkDb).c_str(), r.fixedDb < 0 ? 0.0 : r.govDb - r.fixedDb, r.oracleSetting.c_str(), r.oracleMs,
                      r.oracleDb < 0 ? "-" : fmtDb(r.oracleDb).c_str());
        out << b;
        if (r.fixedDb >= 0 && r.govDb + 0.05 < r.fixedDb) geFixed = false;
        if (r.govDb + 0.05 < r.vtkDb && r.govMs >= r.vtkMs) geVtk = false;
    }
    for (const Row& r : rows) {
        char b[200];
        std::snprintf(b, sizeof b, "VTK auto-adjust at %.0f ms ended at image sample distance %.2f (its ray step it sets from the voxel spacing)\n",
                      r.budget, r.vtkImageSample);
        out << b;
    }
    out << "summary: governor at least as accurate as the best fixed setting at every budget: " << (geFixed ? "yes" : "no")
        << "; never beaten by VTK's auto-adjust at equal or lower achieved time: " << (geVtk ? "yes" : "no") << "\n";
    if (!o.svg.empty()) {
        std::vector<std::pair<double, double>> pts;
        for (const Fixed& f : fixed) pts.push_back({f.ms, f.db});
        writeSvg(o.svg, rows, pts, std::string("Quality governor, ") + comp + ", " + std::to_string(o.width) + "x" + std::to_string(o.height));
        out << "plot: " << o.svg << "\n";
    }
    return 0;
}

} // namespace trephine::bench
