// SPDX-License-Identifier: GPL-2.0-or-later
// bench_rigid [--quick] [--size N] [--case DIR] [--no-analytic] [--staircase-only] [--frames N] [--steps a,b,...]
//             [--reference MM] [--csv FILE] [--svg FILE] [--images DIR]
// Needs an OpenGL context (an X display; Xvfb with Mesa llvmpipe here).
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "bench/rigid_bench.h"
#include "simulation/common/error.h"

int main(int argc, char** argv) {
    trephine::bench::RigidStudyOptions o;
    if (const char* c = std::getenv("TREPHINE_TEST_CASE")) o.caseDir = c;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
        if (a == "--quick") o.size = 256, o.frames = 1, o.referenceStep = 0.1;
        else if (a == "--size") o.size = std::atoi(next().c_str());
        else if (a == "--case") o.caseDir = next();
        else if (a == "--no-analytic") o.analytic = false;
        else if (a == "--frames") o.frames = std::atoi(next().c_str());
        else if (a == "--reference") o.referenceStep = std::atof(next().c_str());
        else if (a == "--iso-reference") o.isoReferenceStep = std::atof(next().c_str());
        else if (a == "--csv") o.csv = next();
        else if (a == "--svg") o.svg = next();
        else if (a == "--images") o.images = next();
        else if (a == "--staircase-only") o.staircaseOnly = true;
        else if (a == "--no-staircase") o.staircase = false;
        else if (a == "--no-sweeps") o.sweeps = false;
        else if (a == "--steps") {
            o.steps.clear();
            std::stringstream s(next());
            for (std::string t; std::getline(s, t, ',');) o.steps.push_back(std::atof(t.c_str()));
        } else {
            std::cerr << "usage: bench_rigid [--quick] [--size N] [--case DIR] [--no-analytic] [--frames N] "
                         "[--steps a,b,...] [--reference MM] [--iso-reference MM] [--csv FILE] [--svg FILE] [--images DIR] [--staircase-only] [--no-staircase] [--no-sweeps]\n";
            return 2;
        }
    }
    try {
        return trephine::bench::runRigidStudy(o, std::cout);
    } catch (const trephine::Error& e) {
        std::cerr << "bench_rigid: " << e.what() << "\n";
        return 1;
    }
}
