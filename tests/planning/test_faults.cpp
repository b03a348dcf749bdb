// SPDX-License-Identifier: GPL-2.0-or-later
// Faults survived without losing work: a process killed (SIGKILL) while it saves a plan or a
// style library or builds a case, a write that fails (file size limit: what a full disk looks like
// to the writer), and a volume too large for memory. Every test really kills or limits a child
// process and then checks what is on disk.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "planning/case/image_io.h"
#include "planning/case/patient_case.h"
#include "planning/plan/plan.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/memory.h"
#include "stylefx/io/library_io.h"

using namespace trephine;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("trephine-faults-" + std::to_string(::getpid())) / name;
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

plan::Plan makePlan(int n, double shift) {
    plan::Plan p;
    p.caseName = "faults";
    for (int i = 0; i < n; ++i) {
        plan::Trajectory t;
        t.name = "Trajectory " + std::to_string(i + 1);
        t.entry = glm::dvec3(30.0 + shift, -10.0 + i * 0.01, 40.0);
        t.target = glm::dvec3(10.0 + shift, 0.0, 10.0 + i * 0.01);
        p.trajectories.push_back(t);
    }
    p.selected = 0;
    return p;
}

/// Runs `body` in a child process and kills it with SIGKILL after `delay`; returns whether the
/// child was still running when killed (false: it had finished on its own).
bool killDuring(const std::function<void()>& body, std::chrono::microseconds delay) {
    const pid_t pid = ::fork();
    if (pid == 0) {
        try {
            body();
        } catch (...) {
            ::_exit(3);
        }
        ::_exit(0);
    }
    std::this_thread::sleep_for(delay);
    ::kill(pid, SIGKILL);
    int st = 0;
    ::waitpid(pid, &st, 0);
    return WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL;
}

/// Runs `body` in a child whose files may not grow past `bytes` (writes beyond it fail with
/// EFBIG, as on a full disk); returns the child's exit status (body's own verdict).
int withFileSizeLimit(std::size_t bytes, const std::function<int()>& body) {
    const pid_t pid = ::fork();
    if (pid == 0) {
        std::signal(SIGXFSZ, SIG_IGN); // report EFBIG to the writer instead of killing it
        rlimit r{rlim_t(bytes), rlim_t(bytes)};
        ::setrlimit(RLIMIT_FSIZE, &r);
        int rc = 90;
        try {
            rc = body();
        } catch (...) {
            rc = 91;
        }
        ::_exit(rc);
    }
    int st = 0;
    ::waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 100 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
}

std::size_t strayTemporaries(const fs::path& dir) {
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string().rfind(".tmp-", 0) == 0;
    return n;
}

} // namespace

TEST(Faults, KillingAPlanSaveAtAnyMomentLeavesAWholePlan) {
    const fs::path dir = scratch("plan");
    const std::string path = (dir / "plan.json").string();
    const plan::Plan a = makePlan(1, 0.0), b = makePlan(400, 5.0); // b is ~100 KB: writes take a while
    plan::savePlan(a, path);
    std::mt19937 rng(7);
    int killedAlive = 0;
    for (int trial = 0; trial < 25; ++trial) {
        const auto delay = std::chrono::microseconds(std::uniform_int_distribution<int>(200, 20000)(rng));
        killedAlive += killDuring([&] {
            for (int i = 0;; ++i) plan::savePlan(i % 2 ? a : b, path); // saving until killed
        }, delay);
        const plan::Plan now = plan::loadPlan(path); // must parse: whole, old or new
        EXPECT_TRUE(now == a || now == b) << "trial " << trial << ": the plan on disk is neither version";
    }
    EXPECT_GE(killedAlive, 20) << "the kills must land while the child is saving";
    // The killed writers' temporaries are cleaned by the next save.
    plan::savePlan(a, path);
    EXPECT_EQ(strayTemporaries(dir), 0u);
    EXPECT_TRUE(plan::loadPlan(path) == a);
}

TEST(Faults, KillingAStyleLibrarySaveLeavesAWholeLibrary) {
    const fs::path dir = scratch("styles");
    const std::string path = (dir / "styles.json").string();
    stylefx::StyleLibrary a = stylefx::defaultLibrary(), b = a;
    for (int i = 0; i < 40; ++i) { // a bigger library: more to write
        stylefx::Style s = a.styles.front();
        s.name = "copy " + std::to_string(i);
        b.styles.push_back(s);
    }
    stylefx::saveLibrary(a, path);
    std::mt19937 rng(11);
    for (int trial = 0; trial < 20; ++trial) {
        const auto delay = std::chrono::microseconds(std::uniform_int_distribution<int>(200, 15000)(rng));
        EXPECT_TRUE(killDuring([&] {
            for (int i = 0;; ++i) stylefx::saveLibrary(i % 2 ? a : b, path);
        }, delay));
        const stylefx::StyleLibrary now = stylefx::loadLibrary(path);
        EXPECT_TRUE(now.styles.size() == a.styles.size() || now.styles.size() == b.styles.size())
            << "trial " << trial << ": " << now.styles.size() << " styles";
    }
}

TEST(Faults, KillingACaseBuildLeavesThePreviousCaseLoadable) {
    // The previous case (a small CT) stays openable however a rebuild (a bigger CT, --force) is
    // killed: while reading, writing its volumes, or swapping the folders in.
    const fs::path dir = scratch("case");
    auto writeCt = [&](const std::string& name, int n, short value) {
        ImageGeometry g;
        g.dims = {n, n, n / 2};
        g.spacing = glm::dvec3(1.0);
        Image img(g, PixelType::Int16, Modality::CT);
        std::get<std::vector<std::int16_t>>(img.buffer()).assign(std::size_t(g.voxelCount()), value);
        writeImage(img, (dir / name).string(), false);
        return (dir / name).string();
    };
    const std::string small = writeCt("small.nrrd", 32, 100), big = writeCt("big.nrrd", 160, 700);
    const std::string out = (dir / "case").string();
    const std::string exe = TREPHINE_BINARY;
    auto build = [&](const std::string& ct) {
        const std::string cmd = exe + " case build --ct " + ct + " --out " + out + " --force --no-brain > /dev/null 2>&1";
        return std::system(cmd.c_str());
    };
    ASSERT_EQ(build(small), 0);
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_EQ(build(big), 0);
    const double full = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(build(small), 0);
    std::mt19937 rng(3);
    int killed = 0;
    for (int trial = 0; trial < 12; ++trial) {
        const auto delay = std::chrono::microseconds(int(std::uniform_real_distribution<double>(0.05, 1.0)(rng) * full * 1e6));
        killed += killDuring([&] {
            ::execl(exe.c_str(), exe.c_str(), "case", "build", "--ct", big.c_str(), "--out", out.c_str(), "--force", "--no-brain",
                    static_cast<char*>(nullptr));
        }, delay);
        const PatientCase c = PatientCase::open(out);
        const int n = c.ct().geometry().dims.x;
        EXPECT_TRUE(n == 32 || n == 160) << "trial " << trial << ": a " << n << "-voxel CT";
        if (n == 160) ASSERT_EQ(build(small), 0); // back to the old one for the next trial
    }
    EXPECT_GE(killed, 8) << "the kills must land while the build runs (it takes " << full << " s)";
    ASSERT_EQ(build(small), 0);
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().find(".building-"), std::string::npos) << "left behind: " << e.path();
}

TEST(Faults, AFailingWriteSaysSoAndKeepsTheOldFile) {
    const fs::path dir = scratch("full");
    const std::string planPath = (dir / "plan.json").string(), stylePath = (dir / "styles.json").string(),
                      imagePath = (dir / "ct.nrrd").string();
    const plan::Plan a = makePlan(1, 0.0), big = makePlan(400, 5.0);
    plan::savePlan(a, planPath);
    stylefx::StyleLibrary lib = stylefx::defaultLibrary();
    stylefx::saveLibrary(lib, stylePath);
    ImageGeometry g;
    g.dims = {16, 16, 8};
    g.spacing = glm::dvec3(1.0);
    Image small(g, PixelType::Int16, Modality::CT);
    writeImage(small, imagePath, false);
    // In a child whose files may not exceed 4 KB: each save fails with a clear Error.
    const int rc = withFileSizeLimit(4096, [&] {
        auto fails = [](const std::function<void()>& f, const std::string& name) {
            try {
                f();
            } catch (const Error& e) {
                const std::string m = e.what();
                std::fprintf(stderr, "save under a 4 KB file limit: %s\n", m.c_str());
                return m.find(name) != std::string::npos && (m.find("File too large") != std::string::npos || m.find("write") != std::string::npos);
            }
            return false;
        };
        stylefx::StyleLibrary bigLib = stylefx::defaultLibrary();
        for (int i = 0; i < 60; ++i) {
            stylefx::Style c = bigLib.styles.front();
            c.name = "copy " + std::to_string(i);
            bigLib.styles.push_back(c);
        }
        ImageGeometry bg;
        bg.dims = {64, 64, 32};
        bg.spacing = glm::dvec3(1.0);
        const Image bigImage(bg, PixelType::Int16, Modality::CT);
        if (!fails([&] { plan::savePlan(big, planPath); }, "plan.json")) return 1;
        if (!fails([&] { stylefx::saveLibrary(bigLib, stylePath); }, "styles.json")) return 2;
        if (!fails([&] { writeImage(bigImage, imagePath, false); }, "ct.nrrd")) return 3;
        return 0;
    });
    EXPECT_EQ(rc, 0) << "1: plan, 2: style library, 3: image save did not fail with a clear Error";
    EXPECT_TRUE(plan::loadPlan(planPath) == a) << "the old plan must be intact";
    EXPECT_EQ(stylefx::loadLibrary(stylePath).styles.size(), lib.styles.size());
    EXPECT_EQ(readImage(imagePath).image.geometry().dims, g.dims);
    EXPECT_EQ(strayTemporaries(dir), 0u) << "a failed save leaves no temporary behind";
}

TEST(Faults, AVolumeTooLargeForMemoryIsAClearErrorNotAnAbort) {
    // A NRRD header announcing 2048 x 2048 x 400 int16 (3.1 GiB) over a few bytes of data, read
    // on a "machine" with 1 GiB available (the budget stands in for the system's memory; the
    // check reads /proc/meminfo the same way). The size is checked before anything is allocated.
    const fs::path dir = scratch("huge");
    const std::string path = (dir / "huge.nrrd").string();
    {
        std::ofstream f(path, std::ios::binary);
        f << "NRRD0004\ntype: short\ndimension: 3\nsizes: 2048 2048 400\nspacings: 0.1 0.1 0.5\nendian: little\nencoding: raw\n\n";
        f << std::string(64, '\0');
    }
    setMemoryBudget(std::size_t(1) << 30);
    try {
        (void)readImage(path);
        FAIL() << "a 3.1 GiB volume cannot have been read into 1 GiB";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("huge.nrrd"), std::string::npos) << m;
        EXPECT_NE(m.find("needs 3.1 GiB"), std::string::npos) << m;
        EXPECT_NE(m.find("only 1.0 GiB"), std::string::npos) << m;
    }
    setMemoryBudget(0);
    // Beyond any machine: more than 2^31 voxels is refused from the header alone.
    {
        std::ofstream f(path, std::ios::binary | std::ios::trunc);
        f << "NRRD0004\ntype: short\ndimension: 3\nsizes: 8192 8192 4096\nspacings: 0.1 0.1 0.1\nendian: little\nencoding: raw\n\n";
    }
    try {
        (void)readImage(path);
        FAIL() << "a 512 GiB volume cannot have been read";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("8192x8192x4096"), std::string::npos) << e.what();
    }
    // The same check guards every volume the program makes.
    ImageGeometry g;
    g.dims = {512, 512, 300};
    g.spacing = glm::dvec3(1.0);
    setMemoryBudget(std::size_t(64) << 20);
    EXPECT_THROW(Image(g, PixelType::Int16, Modality::CT), Error);
    setMemoryBudget(0);
    EXPECT_NO_THROW(Image(g, PixelType::Int16, Modality::CT));
}
