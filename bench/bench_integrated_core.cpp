// SPDX-License-Identifier: GPL-2.0-or-later
// The integrated simulator's core benchmark on a machine without VTK (the GPU machine):
//   bench_integrated_core SCENE_DIR [--cpu] [--seconds S] [--radius MM] [--batch-ms MS] [--guard-ms MS] [--settle S] [--auto-region]
// SCENE_DIR comes from 'trephine bench integrated --export SCENE_DIR'.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>

#include "bench/integrated_core.h"
#include "simulation/fem/tled.h"
#include "viewer/tetray/tetray.h"

int main(int argc, char** argv) {
    try {
        if (argc < 2) {
            std::fprintf(stderr, "usage: bench_integrated_core SCENE_DIR [--cpu] [--seconds S] [--radius MM] [--batch-ms MS] [--guard-ms MS] [--settle S] [--auto-region] [--assembly atomic|gather|ell|sliced-ell|tiled]\n");
            return 2;
        }
        trephine::bench::IntegratedCoreOptions o;
        for (int i = 2; i < argc; ++i) {
            const std::string a = argv[i];
            if (a == "--cpu") o.gpu = false;
            else if (a == "--auto-region") o.autoRegion = true;
            else if (a == "--seconds" && i + 1 < argc) o.seconds = std::atof(argv[++i]);
            else if (a == "--radius" && i + 1 < argc) o.femRadius = std::atof(argv[++i]);
            else if (a == "--batch-ms" && i + 1 < argc) o.batchS = 1e-3 * std::atof(argv[++i]);
            else if (a == "--guard-ms" && i + 1 < argc) o.guardS = 1e-3 * std::atof(argv[++i]);
            else if (a == "--assembly" && i + 1 < argc) o.gpuAssembly = trephine::fem::assemblyFromString(argv[++i]);
            else if (a == "--settle" && i + 1 < argc) o.settleS = std::atof(argv[++i]);
            else throw std::runtime_error("unknown argument " + a);
        }
        const auto scene = trephine::bench::loadBrainBenchScene(argv[1]);
        std::cout << "# Integrated simulator, core parts: " << scene.brain.tetCount() << " brain tets, GPU "
                  << (trephine::fem::cudaBackendAvailable() ? trephine::fem::cudaDeviceName() : std::string("none"))
                  << ", FEM assembly on the GPU: " << trephine::fem::toString(o.gpuAssembly) << "\n";
        return trephine::bench::runIntegratedCore(scene, o, std::cout);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_integrated_core: %s\n", e.what());
        return 1;
    }
}
