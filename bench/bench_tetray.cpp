// SPDX-License-Identifier: GPL-2.0-or-later
// bench_tetray [--quick] [--cpu] [--size N] [--volume N] [--tets N,N,...] [--sweep-tets N] [--frames N]
//              [--svg FILE] [--csv FILE]
// bench_tetray --crossover [--crossover-volumes N,N,...] [--crossover-size WxH] [--crossover-tets N] [--scene DIR]
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "bench/tetray_bench.h"
#include "simulation/common/error.h"

int main(int argc, char** argv) {
    trephine::bench::TetrayStudyOptions o;
    trephine::bench::CrossoverOptions x;
    bool crossover = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
        if (a == "--quick") o.size = 192, o.volume = 64, o.tets = {1700, 11000}, o.sweepTets = 11000, o.frames = 2, o.referenceStep = 0.1f;
        else if (a == "--cpu") o.cpu = x.cpu = true;
        else if (a == "--crossover") crossover = true;
        else if (a == "--scene") x.scene = next();
        else if (a == "--crossover-volumes") {
            x.volumes.clear();
            std::stringstream s(next());
            for (std::string t; std::getline(s, t, ',');) x.volumes.push_back(std::atoi(t.c_str()));
        } else if (a == "--crossover-size") {
            const std::string v = next();
            x.width = std::atoi(v.c_str());
            x.height = std::atoi(v.substr(v.find('x') + 1).c_str());
        } else if (a == "--crossover-tets") x.tets = std::atoi(next().c_str());
        else if (a == "--size") o.size = std::atoi(next().c_str());
        else if (a == "--volume") o.volume = std::atoi(next().c_str());
        else if (a == "--frames") o.frames = x.frames = std::atoi(next().c_str());
        else if (a == "--sweep-tets") o.sweepTets = std::atoi(next().c_str());
        else if (a == "--svg") o.svg = next();
        else if (a == "--csv") o.csv = x.csv = next();
        else if (a == "--tets") {
            o.tets.clear();
            std::stringstream s(next());
            for (std::string t; std::getline(s, t, ',');) o.tets.push_back(std::atoi(t.c_str()));
        } else {
            std::cerr << "usage: bench_tetray [--quick] [--cpu] [--size N] [--volume N] [--tets N,N,...] [--sweep-tets N] [--frames N] "
                         "[--svg FILE] [--csv FILE]\n"
                         "       bench_tetray --crossover [--crossover-volumes N,N,...] [--crossover-size WxH] [--crossover-tets N] "
                         "[--scene DIR] [--frames N] [--cpu] [--csv FILE]\n";
            return 2;
        }
    }
    try {
        return crossover ? trephine::bench::runTetrayCrossover(x, std::cout) : trephine::bench::runTetrayStudy(o, std::cout);
    } catch (const trephine::Error& e) {
        std::cerr << "bench_tetray: " << e.what() << "\n";
        return 1;
    }
}
