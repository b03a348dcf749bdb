// SPDX-License-Identifier: GPL-2.0-or-later
// bench_mesh [--case DIR] [--sizes N,N,...] [--register]
// Meshing time and peak memory versus element count, from the default case's brain mask in CT
// space and from a synthetic sphere; optionally the registration time of the default case.
// Each size runs in a child process so its peak memory is its own.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "planning/brain/brain_model.h"
#include "planning/case/patient_case.h"

using namespace trephine;

namespace {

Image sphere() {
    ImageGeometry g;
    g.dims = {140, 140, 140};
    g.origin = glm::dvec3(-69.5);
    Image m(g, PixelType::UInt8, Modality::Mask);
    auto px = m.pixels<std::uint8_t>();
    for (int z = 0; z < 140; ++z)
        for (int y = 0; y < 140; ++y)
            for (int x = 0; x < 140; ++x) px[g.linearIndex(x, y, z)] = glm::length(g.indexToPatient({x, y, z})) < 62;
    return m;
}

struct Result {
    double seconds = 0;
    long tets = 0, peakKb = 0;
    double minDihedral = 0;
    long slivers = 0;
};

Result runChild(const Image& mask, int target) {
    int fd[2];
    if (pipe(fd) != 0) return {};
    const pid_t pid = fork();
    if (pid == 0) {
        close(fd[0]);
        Result r;
        const auto t0 = std::chrono::steady_clock::now();
        try {
            const ImageGeometry g = mask.geometry();
            const TetMesh m = brain::meshMask(mask, target, [&](const glm::dvec3& p) { return g.patientToIndex(p); });
            r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            r.tets = long(m.tetCount());
            const MeshQuality q = meshQuality(m);
            r.minDihedral = q.minDihedralDeg;
            r.slivers = long(q.slivers);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "meshing %d failed: %s\n", target, e.what());
        }
        rusage u{};
        getrusage(RUSAGE_SELF, &u);
        r.peakKb = u.ru_maxrss;
        if (write(fd[1], &r, sizeof r) != ssize_t(sizeof r)) _exit(1);
        _exit(0);
    }
    close(fd[1]);
    Result r;
    if (read(fd[0], &r, sizeof r) != ssize_t(sizeof r)) r = {};
    close(fd[0]);
    int st = 0;
    waitpid(pid, &st, 0);
    return r;
}

} // namespace

int main(int argc, char** argv) {
    std::string caseDir = "out/cases/default";
    std::vector<int> sizes{1700, 11000, 53000, 135000, 320000, 520000, 1000000};
    bool doRegister = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--case" && i + 1 < argc) caseDir = argv[++i];
        else if (a == "--register") doRegister = true;
        else if (a == "--sizes" && i + 1 < argc) {
            sizes.clear();
            std::stringstream s(argv[++i]);
            for (std::string t; std::getline(s, t, ',');) sizes.push_back(std::atoi(t.c_str()));
        } else {
            std::fprintf(stderr, "usage: bench_mesh [--case DIR] [--sizes N,N,...] [--register]\n");
            return 2;
        }
    }
    std::vector<std::pair<std::string, Image>> shapes;
    try {
        shapes.emplace_back("brain (CT space)", readImage(PatientCase::open(caseDir).brainMaskCtPath()).image);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: brain rows skipped (build the default case first)\n", e.what());
    }
    shapes.emplace_back("sphere r=62 mm", sphere());
    std::printf("Meshing benchmark (TetGen 1.5, 1 thread; %ld cores here)\n", sysconf(_SC_NPROCESSORS_ONLN));
    std::printf("%-18s %9s %9s %9s %11s %11s %8s\n", "shape", "asked", "tets", "seconds", "peak MiB", "min dihed", "slivers");
    double lastSeconds = 0;
    long lastTets = 0;
    for (const auto& [name, mask] : shapes)
        for (int n : sizes) {
            const Result r = runChild(mask, n);
            std::printf("%-18s %9d %9ld %9.2f %11.1f %11.2f %8ld\n", name.c_str(), n, r.tets, r.seconds, r.peakKb / 1024.0,
                        r.minDihedral, r.slivers);
            std::fflush(stdout);
            if (name.rfind("brain", 0) == 0) lastSeconds = r.seconds, lastTets = r.tets;
        }
    if (doRegister) {
        const auto t0 = std::chrono::steady_clock::now();
        PatientCase c = PatientCase::open(caseDir);
        const Image cavity = brain::segmentIntracranialCavity(c.ct());
        const double seg = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const brain::RegistrationResult r = brain::registerMriToCt(c.ct(), cavity, c.mri(), c.brainMask(), {});
        std::printf("default case: cavity segmentation %.1f s, registration %.1f s; fit inside %.1f %%, Dice %.3f\n", seg, r.seconds,
                    100 * r.final.inside, r.final.dice);
    }
    std::printf("summary: brain mesh of %ld tets in %.1f s\n", lastTets, lastSeconds);
    return 0;
}
