// SPDX-License-Identifier: GPL-2.0-or-later
// bench_fem [--quick] [--no-cpu] [--no-gpu] [--validate] [--svg FILE] [--sizes N,N,...]
//           [--scene DIR [--profile ASSEMBLY]] [--seconds S]
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <sstream>

#include "bench/fem_bench.h"

int main(int argc, char** argv) {
    trephine::bench::FemBenchOptions o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--quick") o.sizes = {12000, 53000}, o.seconds = 0.2;
        else if (a == "--no-cpu") o.cpu = false;
        else if (a == "--no-gpu") o.gpu = false;
        else if (a == "--validate") o.validate = true;
        else if (a == "--cantilever-study") o.cantileverStudy = true, o.sizes.clear(), o.agreement = false;
        else if (a == "--svg" && i + 1 < argc) o.svg = argv[++i];
        else if (a == "--cpu-max" && i + 1 < argc) o.cpuMaxTets = std::atoi(argv[++i]);
        else if (a == "--scene" && i + 1 < argc) o.scene = argv[++i];
        else if (a == "--profile" && i + 1 < argc) o.profileAssembly = argv[++i];
        else if (a == "--seconds" && i + 1 < argc) o.seconds = std::atof(argv[++i]);
        else if (a == "--sizes" && i + 1 < argc) {
            o.sizes.clear();
            std::stringstream s(argv[++i]);
            for (std::string t; std::getline(s, t, ',');) o.sizes.push_back(std::atoi(t.c_str()));
        } else {
            std::cerr << "usage: bench_fem [--quick] [--no-cpu] [--no-gpu] [--validate] [--svg FILE] [--sizes N,N,...] [--cpu-max N]\n"
                         "                 [--scene DIR [--profile ASSEMBLY]] [--seconds S]\n";
            return 2;
        }
    }
    return trephine::bench::runFemBench(o, std::cout);
}
