// SPDX-License-Identifier: GPL-2.0-or-later
// `trephine calibrate`: the quality governor's trade tables on this machine (see quality_calibration.h).
#include <tuple>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include <CLI/CLI.hpp>

#include "app/cli.h"
#include "app/quality_calibration.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "viewer/core/volume_preset.h"

namespace trephine::app {

void printTables(const std::vector<session::TradeTable>& tables) {
    for (const session::TradeTable& t : tables) {
        std::printf("== %s (%s; %.0f pixels, %.1f ms of each frame fixed)\n", t.component.c_str(), t.source.c_str(), t.pixels, t.fixedMs);
        std::printf("  %-52s %10s %9s %9s  front\n", "setting", "ms", "dB", "dB at 4x");
        const std::vector<int> front = session::paretoFront(t);
        for (std::size_t i = 0; i < t.points.size(); ++i) {
            const session::TradePoint& p = t.points[i];
            const bool on = std::find(front.begin(), front.end(), int(i)) != front.end();
            char e4[32] = "";
            if (!std::isnan(p.errorDb4x)) std::snprintf(e4, sizeof e4, "%.2f", p.errorDb4x);
            if (std::isfinite(p.errorDb))
                std::printf("  %-52s %10.1f %9.2f %9s  %s\n", p.label.c_str(), p.costMs, p.errorDb, e4, on ? "*" : "");
            else
                std::printf("  %-52s %10.1f %9s %9s  %s\n", p.label.c_str(), p.costMs, "ref", e4, on ? "*" : "");
        }
    }
}

void addQualityVerbs(CLI::App& app, int& rc) {
    struct Args {
        std::string caseFolder, size = "192x144", out, preset = "CT-Bone";
        bool quick = false, print = false;
    };
    auto a = std::make_shared<Args>();
    CLI::App* cal = app.add_subcommand("calibrate",
                                       "Measure the quality governor's trade tables on this machine (the 3D pane's skull: frame time and PSNR "
                                       "of each setting against the converged reference) and cache them in the config folder");
    cal->add_option("--case", a->caseFolder, "Case whose CT is rendered")->required();
    cal->add_option("--size", a->size, "WIDTHxHEIGHT of the calibration renders (default 192x144; costs scale with pixels)");
    cal->add_option("--preset", a->preset, "Transfer-function preset (CT-Bone has the bone isosurface)");
    cal->add_option("--out", a->out, "Write the tables to this JSON file instead of the cache");
    cal->add_flag("--quick", a->quick, "Fewer settings and a coarser reference (about a third of the time)");
    cal->add_flag("--print", a->print, "Print the cached tables of this machine (or the shipped defaults) and exit");
    cal->callback([a, &rc] {
        const MachineKey key = currentMachine();
        if (a->print) {
            const LoadedTables t = loadTables(key, configFolder(), {});
            std::printf("machine: %s (%s)\ntables: %s\n", key.renderer.c_str(), key.build.c_str(), t.origin.c_str());
            if (!t.message.empty()) std::printf("note: %s\n", t.message.c_str());
            printTables(t.tables);
            rc = 0;
            return;
        }
        PatientCase c = PatientCase::open(a->caseFolder);
        CalibrationOptions o;
        std::tie(o.width, o.height) = parseSize(a->size);
        o.quick = a->quick;
        o.progress = stderrProgress();
        const std::vector<session::TradeTable> tables = calibrateSkull(c.ct(), viewer::builtinPreset(a->preset), o);
        printTables(tables);
        if (!a->out.empty()) {
            writeTextAtomically(a->out, tablesToJson(tables, key));
            std::printf("wrote %s\n", a->out.c_str());
        } else {
            std::printf("cached in %s\n", saveTables(tables, key, configFolder()).c_str());
        }
        rc = 0;
    });
}

} // namespace trephine::app
