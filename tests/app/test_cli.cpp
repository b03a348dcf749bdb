// SPDX-License-Identifier: GPL-2.0-or-later
// The `trephine` binary as a user runs it: verbs, --help, geometry printed by `info` for both
// real scans, and bad input giving a message that names the file and a non-zero exit.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <thread>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/support/test_data.h"
#include "viewer/core/offscreen.h"

using namespace trephine;

namespace {
struct CliRun {
    int code;
    std::string out;
};
CliRun run(const std::string& args, const std::string& env = "") {
    const std::string cmd = (env.empty() ? "" : "env " + env + " ") + std::string(TREPHINE_BINARY) + " " + args + " 2>&1";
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

// What this machine renders with: info --gl names VTK's OpenGL context and the CUDA device;
// --glx-probe walks GLX step by step to a current context (here Mesa under Xvfb).
TEST(Cli, InfoSaysWhatThisMachineRendersWith) {
    CliRun r = run("info --gl " + test::kColinT1);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(has(r.out, "dimensions:  181 x 217 x 181")) << r.out;
    EXPECT_TRUE(has(r.out, "renderer:    ")) << r.out;
    EXPECT_TRUE(has(r.out, "version:     ")) << r.out;
    EXPECT_TRUE(has(r.out, "CUDA:        ")) << r.out;
    r = run("info --glx-probe");
    if (r.code != 0 && has(r.out, "cannot open the X display")) {
        // The display answered `info --gl` a moment ago: one refused connection is Xvfb under a
        // loaded CI (seen once, 2026-12-21, beside the EGL test), not GLX. Once more, said.
        std::printf("info --glx-probe: the X display refused a connection; trying once more\n");
        std::this_thread::sleep_for(std::chrono::seconds(1));
        r = run("info --glx-probe");
    }
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(has(r.out, "GLX extension: yes")) << r.out;
    EXPECT_TRUE(has(r.out, "glXChooseFBConfig + double buffer")) << r.out;
    EXPECT_TRUE(has(r.out, "context: created")) << r.out;
    EXPECT_TRUE(has(r.out, "GL_RENDERER ")) << r.out;
    // Without a scan or a flag, info says what it needs.
    r = run("info");
    EXPECT_NE(r.code, 0);
    EXPECT_TRUE(has(r.out, "FILE is required")) << r.out;
}

// Off-screen OpenGL without an X server: TREPHINE_GL=egl (and, with DISPLAY unset, the default)
// draws on an EGL device (Mesa's software device here, NVIDIA's on the GPU machine, where its
// GLX finds no config on Xvfb). The skull's refined isosurface with the drill's soft shadow and
// the brain layer composited over it come out as GLX draws them, and a wrong setting says so.
TEST(Cli, RendersWithoutAnXServerThroughEgl) {
    const std::string noX = "-u DISPLAY";
    CliRun r = run("info --gl", noX + " TREPHINE_GL=egl");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(has(r.out, "OpenGL via:  EGL: EGL device")) << r.out;
    EXPECT_TRUE(has(r.out, "version:     ")) << r.out;
    r = run("info --gl", noX); // auto: no DISPLAY, so EGL
    EXPECT_TRUE(has(r.out, "OpenGL via:  EGL")) << r.out;

    const std::string dir = test::scratchDir("cli-egl");
    const std::string c = test::defaultCaseDir();
    for (const std::string views : {std::string("--skull-mode iso --drill 2 --shadows soft"), std::string("--brain-volume --push 8")}) {
        const std::string args = "render --case " + c + " --view 3d " + views + " --size 160x120 --out ";
        const CliRun glx = run(args + dir + "/glx.png", "TREPHINE_GL=glx");
        ASSERT_EQ(glx.code, 0) << glx.out;
        const CliRun egl = run(args + dir + "/egl.png", noX + " TREPHINE_GL=egl");
        ASSERT_EQ(egl.code, 0) << egl.out;
        const viewer::RgbImage a = viewer::readPng(dir + "/glx.png"), b = viewer::readPng(dir + "/egl.png");
        ASSERT_EQ(a.rgb.size(), b.rgb.size());
        double se = 0;
        std::size_t lit = 0;
        for (std::size_t i = 0; i < a.rgb.size(); ++i) {
            const double d = double(a.rgb[i]) - double(b.rgb[i]);
            se += d * d;
            lit += b.rgb[i] > 60;
        }
        const double mse = se / double(a.rgb.size());
        const double psnr = mse == 0 ? 99.0 : 10 * std::log10(255.0 * 255.0 / mse);
        EXPECT_GE(psnr, 50.0) << views << ": EGL and GLX images differ";
        EXPECT_GT(lit, a.rgb.size() / 20) << views << ": the EGL image is nearly black";
    }

    // The GUI itself without an X server (how it is measured on a GPU server): Qt's eglfs on the
    // EGL device, a pbuffer for its screen (TREPHINE_EGL_SCREEN), the simulator started on a plan.
    {
        const std::string g = dir + "/guicase";
        std::filesystem::remove_all(g);
        std::filesystem::copy(c, g, std::filesystem::copy_options::recursive);
        ASSERT_EQ(run("plan new --case " + g + " --name R --entry -40,-45,62 --target -18,0,12 --out " + g + "/plan.json").code, 0);
        const std::string png = dir + "/gui_eglfs.png";
        const CliRun gui = run("--case " + g + " --simulate --unfinished set-aside --screenshot " + png,
                               noX + " QT_QPA_PLATFORM=eglfs QT_QPA_EGLFS_INTEGRATION=none QT_QPA_EGLFS_FB=/dev/zero "
                                     "QT_QPA_EGLFS_WIDTH=1280 QT_QPA_EGLFS_HEIGHT=800 QT_QPA_EGLFS_PHYSICAL_WIDTH=300 "
                                     "QT_QPA_EGLFS_PHYSICAL_HEIGHT=190 EGL_PLATFORM=surfaceless TREPHINE_EGL_SCREEN=1280x800");
        ASSERT_EQ(gui.code, 0) << gui.out;
        const viewer::RgbImage im = viewer::readPng(png);
        EXPECT_EQ(im.width, 1280); // the full-screen simulator fills the pbuffer "screen"
        EXPECT_EQ(im.height, 800);
        // the skull (bright bone) fills part of the 3D view below the menus and the overlay
        std::size_t bone = 0;
        for (int y = im.height / 3; y < im.height; ++y)
            for (int x = 0; x < im.width; ++x) bone += im.px(x, y)[0] > 150 && im.px(x, y)[1] > 150;
        EXPECT_GT(bone, std::size_t(im.width) * im.height / 20) << "no bone in the eglfs screenshot " << png;
    }

    r = run("info --gl", "TREPHINE_GL=vulkan");
    EXPECT_TRUE(has(r.out, "TREPHINE_GL='vulkan' is not one of glx, egl, auto")) << r.out;
    r = run("render --case " + c + " --view 3d --size 32x32 --out " + dir + "/x.png", noX + " TREPHINE_GL=glx");
    EXPECT_NE(r.code, 0);
    EXPECT_TRUE(has(r.out, "TREPHINE_GL=glx but DISPLAY is not set")) << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir + "/x.png"));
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

// The training report as a trainee opens it: `sim report` on a recording of the default case,
// opened by a real browser (Debian's chromium, headless): no console message (the page has no
// script, so any would be an error), nothing loaded but the page itself (self-contained), and its
// screenshot shows the score table's coloured cells and the map of the cut.
TEST(Cli, TheSessionReportOpensInABrowserWithTheScoreTableAndTheMap) {
    const std::string c = test::defaultCaseDir();
    ASSERT_FALSE(c.empty());
    // scripts/setup installs chromium: without it this machine is not set up, which is a failure, not a skip.
    ASSERT_EQ(std::system("command -v chromium >/dev/null 2>&1"), 0) << "chromium is missing: run scripts/setup (it installs the browser this test opens the report in)";
    const auto dir = std::filesystem::temp_directory_path() / ("trephine_report_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string rec = (dir / "groove.csv").string(), html = (dir / "report.html").string(), png = (dir / "report.png").string();
    ASSERT_EQ(run("sim demo-trajectory --case " + c + " --out " + rec + " --seconds 8").code, 0);
    const CliRun r = run("sim report --case " + c + " --recording " + rec + " --out " + html);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(has(r.out, "against the reference")) << "the default case ships a reference: " << r.out;
    // The browser (its own background requests off: what is left is what the page asks for).
    const std::string cmd = "timeout 120 chromium --headless=new --no-sandbox --disable-gpu --hide-scrollbars --window-size=1100,1400 "
                            "--disable-background-networking --disable-component-update --disable-sync --no-first-run "
                            "--screenshot=" + png + " --enable-logging=stderr --v=1 file://" + html + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    std::string log;
    std::array<char, 4096> buf{};
    while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) log.append(buf.data(), n);
    pclose(p);
    ASSERT_TRUE(std::filesystem::exists(png)) << log.substr(0, 2000);
    std::size_t at = 0;
    int loads = 0;
    while ((at = log.find('\n', at)) != std::string::npos) {
        const std::size_t end = log.find('\n', at + 1);
        const std::string line = log.substr(at + 1, end == std::string::npos ? std::string::npos : end - at - 1);
        EXPECT_FALSE(has(line, ":CONSOLE")) << "the browser's console: " << line;
        if (has(line, "FileURLLoader::Start:")) {
            ++loads;
            EXPECT_TRUE(has(line, "file://" + html)) << "the page loads only itself: " << line;
        }
        at = end == std::string::npos ? end : at + 1;
        if (end == std::string::npos) break;
    }
    EXPECT_GE(loads, 1) << "the browser's log shows the page's load (--v=1)";
    // Self-contained: every picture the page names is inline (the browser's own requests to its
    // vendor's services make its network log useless for this).
    const std::string page = [&] {
        std::ifstream f(html);
        return std::string(std::istreambuf_iterator<char>(f), {});
    }();
    int inlined = 0;
    for (const char* attr : {"src=\"", "href=\""})
        for (std::size_t k = page.find(attr); k != std::string::npos; k = page.find(attr, k + 1)) {
            const std::string v = page.substr(k + std::strlen(attr), 5);
            EXPECT_EQ(v, "data:") << "a reference that is not inline at " << k << ": " << page.substr(k, 80);
            inlined += v == "data:";
        }
    EXPECT_GE(inlined, 5) << "the map, the timeline and three snapshots";
    const viewer::RgbImage im = viewer::readPng(png);
    int scoreCells = 0, mapBone = 0, cut = 0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const std::uint8_t* q = im.px(x, y);
            if (q[1] > 170 && q[0] < 150 && q[2] < 150) ++scoreCells;                            // a good score's green
            if (std::abs(q[0] - 0xe3) < 4 && std::abs(q[1] - 0xdc) < 4 && std::abs(q[2] - 0xcb) < 4) ++mapBone; // intact bone
            if ((std::abs(q[0] - 0xd0) < 10 && std::abs(q[1] - 0x58) < 10 && std::abs(q[2] - 0x2b) < 10) ||
                (std::abs(q[0] - 0xf0) < 10 && std::abs(q[1] - 0xa3) < 10 && std::abs(q[2] - 0x5e) < 10))
                ++cut; // grooved or scratched bone
        }
    EXPECT_GT(scoreCells, 2000) << "the score table's green cells";
    EXPECT_GT(mapBone, 20000) << "the map's intact bone";
    EXPECT_GT(cut, 300) << "the groove on the map";
    std::filesystem::copy_file(png, std::filesystem::temp_directory_path() / "trephine-test-cli-report.png",
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::remove_all(dir);
}

// A recording of another case (its tool 500 mm away from this CT) is refused by name, and a
// corrupt one names its line.
TEST(Cli, SimReportRefusesARecordingOfAnotherCaseOrACorruptOne) {
    const std::string c = test::defaultCaseDir();
    ASSERT_FALSE(c.empty());
    const auto dir = std::filesystem::temp_directory_path() / ("trephine_badrec_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string far = (dir / "far.csv").string(), bad = (dir / "bad.csv").string();
    {
        std::ofstream f(far);
        f << "t,x,y,z,qw,qx,qy,qz,buttons\n";
        for (int i = 0; i < 50; ++i) f << i * 0.01 << ",500,500,500,1,0,0,0,0\n";
        std::ofstream g(bad);
        g << "t,x,y,z,qw,qx,qy,qz,buttons\n0,1,2,3,1,0,0,0,0\n0.01,1,2,banana,1,0,0,0,0\n";
    }
    const CliRun a = run("sim report --case " + c + " --recording " + far + " --out " + (dir / "a.html").string() + " --no-snapshots");
    EXPECT_NE(a.code, 0);
    EXPECT_TRUE(has(a.out, "another case")) << a.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "a.html")) << "no page for a recording that is not this case's";
    const CliRun b = run("sim report --case " + c + " --recording " + bad + " --out " + (dir / "b.html").string() + " --no-snapshots");
    EXPECT_NE(b.code, 0);
    EXPECT_TRUE(has(b.out, "bad.csv")) << b.out;
    std::filesystem::remove_all(dir);
}
