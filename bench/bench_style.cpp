// SPDX-License-Identifier: GPL-2.0-or-later
// bench_style: re-synthesising every sphere map of a 10-style library at 128² after a light drag
// (the designer's live update) must fit in one frame (16 ms). Prints the median of 50 drags.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "stylefx/io/library_io.h"

int main() {
    using namespace trephine::stylefx;
    StyleLibrary lib = defaultLibrary();
    while (lib.styles.size() < 10) {
        Style s = lib.styles[lib.styles.size() % 6];
        s.name += " copy " + std::to_string(lib.styles.size());
        lib.styles.push_back(s);
    }
    std::vector<double> ms;
    for (int i = 0; i < 50; ++i) {
        const float a = 0.05f * float(i);
        lib.light = glm::normalize(glm::vec3(std::cos(a), std::sin(a), 1.0f)); // a drag on the large sphere
        const auto t0 = std::chrono::steady_clock::now();
        const std::vector<SphereMap> maps = synthesizeAll(lib, 128);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        if (maps.size() != 10) return 1;
    }
    std::sort(ms.begin(), ms.end());
    std::printf("| styles | size | median ms | min ms | max ms |\n|---|---|---|---|---|\n| 10 | 128x128 | %.2f | %.2f | %.2f |\n",
                ms[ms.size() / 2], ms.front(), ms.back());
    std::printf("re-synthesis of 10 styles at 128^2 after a light drag: %.2f ms (target <= 16 ms, one thread)\n", ms[ms.size() / 2]);
    return 0;
}
