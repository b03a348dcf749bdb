// SPDX-License-Identifier: GPL-2.0-or-later
// The `trephine` binary as a user runs it: verbs, --help, geometry printed by `info` for both
// real scans, and bad input giving a message that names the file and a non-zero exit.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <sys/wait.h>

#include "tests/support/test_data.h"
#include "viewer/core/offscreen.h"

using namespace trephine;

namespace {
struct CliRun {
    int code;
    std::string out;
};
CliRun run(const std::string& args) {
    const std::string cmd = std::string(TREPHINE_BINARY) + " " + args + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    std::array<char, 4096> buf{};
    while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
    const int st = pclose(p);
    return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
} // namespace

TEST(Cli, InfoOnTheRealCt) {
    CliRun r = run("info " + test::kCraniumInv3);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(has(r.out, "dimensions:  256 x 256 x 108")) << r.out;
    EXPECT_TRUE(has(r.out, "spacing:     0.957031 x 0.957031 x 1.5 mm")) << r.out;
    EXPECT_TRUE(has(r.out, "modality:    CT")) << r.out;
    EXPECT_TRUE(has(r.out, "stated range: -1024 .. 3033")) << r.out;
    EXPECT_TRUE(has(r.out, "direction j: (+0.0000, -1.0000, +0.0000) toward A")) << r.out;
}

TEST(Cli, InfoOnTheRealMri) {
    CliRun r = run("info " + test::kColinT1);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(has(r.out, "dimensions:  181 x 217 x 181")) << r.out;
    EXPECT_TRUE(has(r.out, "spacing:     1 x 1 x 1 mm")) << r.out;
    EXPECT_TRUE(has(r.out, "format:      nifti")) << r.out;
}

TEST(Cli, EveryVerbHasHelp) {
    for (const char* v : {"--help", "case build --help", "info --help", "render --help"}) {
        CliRun r = run(v);
        EXPECT_EQ(r.code, 0) << v << ": " << r.out;
        EXPECT_TRUE(has(r.out, "Usage") || has(r.out, "usage")) << v << ": " << r.out;
    }
}

TEST(Cli, BadInputNamesTheFileAndFails) {
    const std::string dir = test::scratchDir("cli");
    CliRun r = run("info " + dir + "/missing.nrrd");
    EXPECT_EQ(r.code, 1);
    EXPECT_TRUE(has(r.out, dir + "/missing.nrrd: file not found")) << r.out;
    test::writeFile(dir + "/bad.inv3", "not an archive");
    r = run("info " + dir + "/bad.inv3");
    EXPECT_EQ(r.code, 1);
    EXPECT_TRUE(has(r.out, "bad.inv3")) << r.out;
    r = run("case build --ct " + dir + "/missing.nrrd --out " + dir + "/case");
    EXPECT_EQ(r.code, 1);
    EXPECT_TRUE(has(r.out, "missing.nrrd")) << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir + "/case"));
    r = run("case build --out " + dir + "/case");
    EXPECT_NE(r.code, 0);
    r = run("render --case " + dir + "/nocase --view axial --out " + dir + "/x.png");
    EXPECT_EQ(r.code, 1);
    EXPECT_TRUE(has(r.out, "nocase")) << r.out;
    r = run("render --case " + test::defaultCaseDir() + " --view oblique --out " + dir + "/x.png");
    EXPECT_NE(r.code, 0);
    r = run("render --case " + test::defaultCaseDir() + " --view axial --size 12by34 --out " + dir + "/x.png");
    EXPECT_EQ(r.code, 1);
    EXPECT_TRUE(has(r.out, "--size")) << r.out;
    r = run("frobnicate");
    EXPECT_NE(r.code, 0);
}

TEST(Cli, DefaultCaseIsReusedAndRenders) {
    CliRun r = run("case build --default --out " + test::defaultCaseDir());
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(has(r.out, "reused up-to-date")) << r.out;
    const std::string png = test::scratchDir("cli-render") + "/coronal.png";
    r = run("render --case " + test::defaultCaseDir() + " --view coronal --size 96x80 --out " + png);
    ASSERT_EQ(r.code, 0) << r.out;
    const viewer::RgbImage im = viewer::readPng(png);
    EXPECT_EQ(im.width, 96);
    EXPECT_EQ(im.height, 80);
}

TEST(Cli, RendersTheDeformedBrainWithTheTetrahedralRayCaster) {
    const std::string dir = test::scratchDir("cli-brain");
    for (const char* mode : {"fvr", "iso"}) {
        const std::string png = dir + "/brain_" + mode + ".png";
        const CliRun r = run("render --case " + test::defaultCaseDir() + " --view 3d --brain-volume --no-skull --push 15 --mode " + mode +
                             " --smooth-gradients --size 120x100 --out " + png);
        ASSERT_EQ(r.code, 0) << r.out;
        EXPECT_TRUE(has(r.out, "rays traced")) << r.out;
        const viewer::RgbImage im = viewer::readPng(png);
        EXPECT_EQ(im.width, 120);
        EXPECT_EQ(im.height, 100);
    }
    const CliRun bad = run("render --case " + test::defaultCaseDir() + " --view 3d --brain-volume --mode mip --out " + dir + "/x.png");
    EXPECT_NE(bad.code, 0);
    EXPECT_TRUE(has(bad.out, "mip")) << bad.out;
}
