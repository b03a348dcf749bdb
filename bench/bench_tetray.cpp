// SPDX-License-Identifier: GPL-2.0-or-later
// bench_tetray [--quick] [--cpu] [--size N] [--volume N] [--tets N,N,...] [--sweep-tets N] [--frames N]
//              [--svg FILE] [--csv FILE]
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "bench/tetray_bench.h"
#include "simulation/common/error.h"

int main(int argc, char** argv) {
    trephine::bench::TetrayStudyOptions o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
        if (a == "--quick") o.size = 192, o.volume = 64, o.tets = {1700, 11000}, o.sweepTets = 11000, o.frames = 2, o.referenceStep = 0.1f;
        else if (a == "--cpu") o.cpu = true;
        else if (a == "--size") o.size = std::atoi(next().c_str());
        else if (a == "--volume") o.volume = std::atoi(next().c_str());
        else if (a == "--frames") o.frames = std::atoi(next().c_str());
        else if (a == "--sweep-tets") o.sweepTets = std::atoi(next().c_str());
        else if (a == "--svg") o.svg = next();
        else if (a == "--csv") o.csv = next();
        else if (a == "--tets") {
            o.tets.clear();
            std::stringstream s(next());
            for (std::string t; std::getline(s, t, ',');) o.tets.push_back(std::atoi(t.c_str()));
        } else {
            std::cerr << "usage: bench_tetray [--quick] [--cpu] [--size N] [--volume N] [--tets N,N,...] [--sweep-tets N] [--frames N] "
                         "[--svg FILE] [--csv FILE]\n";
            return 2;
        }
    }
    try {
        return trephine::bench::runTetrayStudy(o, std::cout);
    } catch (const trephine::Error& e) {
        std::cerr << "bench_tetray: " << e.what() << "\n";
        return 1;
    }
}
