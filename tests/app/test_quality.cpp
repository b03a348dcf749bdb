// SPDX-License-Identifier: GPL-2.0-or-later
// The quality governor's tables on disk (app/quality_calibration.h): the cache's JSON, a missing,
// corrupt or foreign cache (recalibrates and says so; without a calibration, the shipped
// defaults), and the shipped defaults themselves. No display.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <unistd.h>
#include <fstream>

#include "app/quality_calibration.h"
#include "simulation/common/error.h"

using namespace trephine;
using namespace trephine::app;
namespace fs = std::filesystem;

namespace {

std::vector<session::TradeTable> synthetic(double scale) {
    session::TradeTable t;
    t.component = kSkullFvr;
    t.pixels = 100;
    t.fixedMs = 2;
    t.source = "synthetic";
    for (int i = 1; i <= 4; ++i) t.points.push_back({"step " + std::to_string(i), {{"sample_mm", double(i)}}, scale * 40.0 / i, 20.0 + 5 * (4 - i)});
    t.points.push_back({"reference", {{"sample_mm", 0.1}}, scale * 400, std::numeric_limits<double>::infinity()});
    return {t};
}

struct TempFolder {
    fs::path path;
    TempFolder() : path(fs::temp_directory_path() / ("trephine_quality_" + std::to_string(::getpid()) + "_" + std::to_string(rand()))) {
        fs::create_directories(path);
    }
    ~TempFolder() { fs::remove_all(path); }
};

} // namespace

TEST(QualityTables, TheCacheKeepsEveryFieldAndTheReferenceThroughJson) {
    const MachineKey key{"llvmpipe (LLVM 15.0.6, 256 bits)", "trephine 0.1, gcc 12"};
    MachineKey back;
    const auto t = tablesFromJson(tablesToJson(synthetic(1.0), key), "test.json", &back);
    EXPECT_EQ(back.renderer, key.renderer);
    EXPECT_EQ(back.build, key.build);
    ASSERT_EQ(t.size(), 1u);
    EXPECT_EQ(t[0].component, kSkullFvr);
    EXPECT_DOUBLE_EQ(t[0].fixedMs, 2.0);
    ASSERT_EQ(t[0].points.size(), 5u);
    EXPECT_DOUBLE_EQ(t[0].points[1].costMs, 20.0);
    EXPECT_DOUBLE_EQ(t[0].points[1].knobs.at("sample_mm"), 2.0);
    EXPECT_TRUE(std::isinf(t[0].points[4].errorDb)); // null in JSON
    // Keys differ by renderer and by build.
    EXPECT_NE(key.fileName(), (MachineKey{"NVIDIA H100", key.build}).fileName());
    EXPECT_NE(key.fileName(), (MachineKey{key.renderer, "trephine 0.2"}).fileName());
}

TEST(QualityTables, BadCacheFilesAreRefusedNamingTheFileAndTheProblem) {
    const auto expectError = [](const std::string& text, const std::string& part) {
        try {
            tablesFromJson(text, "/tmp/q.json");
            ADD_FAILURE() << "accepted: " << text;
        } catch (const Error& e) {
            const std::string m = e.what();
            EXPECT_EQ(m.rfind("/tmp/q.json", 0), 0u) << m;
            EXPECT_NE(m.find(part), std::string::npos) << m;
        }
    };
    expectError("{ not json", "not JSON");
    expectError(R"({"format": "something else"})", "not a Trephine quality-table file");
    expectError(R"({"format": "trephine-quality-tables", "version": 7})", "version 7");
    const std::string good = tablesToJson(synthetic(1.0), {"r", "b"});
    std::string neg = good;
    neg.replace(neg.find("\"cost_ms\": 40"), 13, "\"cost_ms\": -4");
    expectError(neg, "is not a finite non-negative time");
    std::string noPoints = good;
    noPoints.replace(noPoints.find("\"points\""), 8, "\"pointz\"");
    expectError(noPoints, "points");
}

TEST(QualityTables, AMissingCorruptOrForeignCacheRecalibratesAndSaysWhy) {
    TempFolder dir;
    const MachineKey key{"llvmpipe (test)", "trephine test build"};
    int calibrations = 0;
    const auto calibrate = [&] {
        ++calibrations;
        return synthetic(1.0 + calibrations);
    };
    // Missing: calibrates and caches.
    LoadedTables t = loadTables(key, dir.path.string(), calibrate);
    EXPECT_EQ(calibrations, 1);
    EXPECT_NE(t.message.find("no measured tables for this machine yet"), std::string::npos) << t.message;
    EXPECT_NE(t.origin.find("calibrated now, cached in"), std::string::npos) << t.origin;
    const fs::path cache = dir.path / key.fileName();
    ASSERT_TRUE(fs::exists(cache));
    // Present: read, not recalibrated.
    t = loadTables(key, dir.path.string(), calibrate);
    EXPECT_EQ(calibrations, 1);
    EXPECT_EQ(t.origin, "cache " + cache.string());
    EXPECT_TRUE(t.message.empty());
    EXPECT_DOUBLE_EQ(t.tables[0].points[0].costMs, 80.0); // the first calibration's (scale 2)
    // Corrupt (a crash mid-write by another program, a full disk): recalibrates, says so, rewrites.
    std::ofstream(cache) << "{\"format\": \"trephine-quality-tables\", \"version\": 1, \"tab";
    t = loadTables(key, dir.path.string(), calibrate);
    EXPECT_EQ(calibrations, 2);
    EXPECT_NE(t.message.find("unreadable"), std::string::npos) << t.message;
    EXPECT_NE(t.message.find(cache.string()), std::string::npos) << t.message;
    EXPECT_DOUBLE_EQ(loadTables(key, dir.path.string(), calibrate).tables[0].points[0].costMs, 120.0);
    EXPECT_EQ(calibrations, 2);
    // A cache copied from another machine under this name: not trusted.
    const MachineKey other{"NVIDIA H200", key.build};
    std::ofstream(cache) << tablesToJson(synthetic(9.0), other);
    t = loadTables(key, dir.path.string(), calibrate);
    EXPECT_EQ(calibrations, 3);
    EXPECT_NE(t.message.find("measured on NVIDIA H200"), std::string::npos) << t.message;
    // No calibration allowed (the GUI before the user asks): the shipped defaults, said.
    fs::remove(cache);
    t = loadTables(key, dir.path.string(), {});
    EXPECT_EQ(calibrations, 3);
    EXPECT_EQ(t.origin, "shipped defaults");
    EXPECT_NE(t.message.find("run trephine calibrate"), std::string::npos);
    EXPECT_FALSE(fs::exists(cache));
}

TEST(QualityTables, TheShippedDefaultsHoldBothSkullModesWithARealFront) {
    const auto t = shippedTables();
    session::QualityGovernor g;
    g.setTables(t); // validates
    for (const char* c : {kSkullFvr, kSkullIso}) {
        const session::TradeTable* tab = g.table(c);
        ASSERT_NE(tab, nullptr) << c;
        const auto front = session::paretoFront(*tab);
        EXPECT_GE(front.size(), 4u) << c;
        // Finer is dearer and better along the front (the measured trade, not a flat table).
        EXPECT_GT(tab->points[std::size_t(front.back())].costMs, 3 * tab->points[std::size_t(front.front())].costMs) << c;
        EXPECT_GT(std::min(tab->points[std::size_t(front.back())].errorDb, tab->convergedDb),
                  tab->points[std::size_t(front.front())].errorDb + 15) << c;
    }
}
