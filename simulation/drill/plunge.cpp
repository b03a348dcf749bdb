// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/drill/plunge.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "simulation/common/error.h"
#include "simulation/image/ray_march.h"

namespace trephine::drill {

PlungeResult plungeBurr(BoneField& bone, const BurrGeometry& burr, const PlungeOptions& o, const DrillParams& params) {
    const glm::dvec3 dir = glm::normalize(o.target - o.entry);
    auto isBone = [&](const glm::dvec3& p) { return bone.sample(p) >= 0.5f; };
    const auto span = firstSpan(o.entry - 15.0 * dir, dir, 0.0, 80.0, 0.1, 2.0, 55.0, isBone);
    if (!span) throw Error("burr hole: no bone along the line within 40 mm of the entry");
    PlungeResult r;
    r.outerMm = span->start - 15.0;
    r.innerMm = span->end - 15.0;
    // The material along the line before any drilling: runs of cortical (hardness ≥ 0.5) and
    // cancellous bone inside the skull, shorter runs than 0.3 mm merged into their neighbours.
    for (double d = r.outerMm; d <= r.innerMm + 1e-9; d += 0.1) {
        const glm::dvec3 p = o.entry + d * dir;
        if (bone.sample(p) < 0.5f && !r.layers.empty()) continue; // a gap (a canal): keeps the run
        const bool cortical = bone.hardness(p) >= 0.5f;
        if (r.layers.empty() || r.layers.back().cortical != cortical) r.layers.push_back({cortical, d - r.outerMm, d - r.outerMm, 0, 0});
        r.layers.back().toMm = d - r.outerMm;
    }
    while (r.layers.size() > 1 && r.layers.back().toMm - r.layers.back().fromMm < 0.3) { // a blurred surface's sliver
        r.layers[r.layers.size() - 2].toMm = r.layers.back().toMm;
        r.layers.pop_back();
    }
    while (r.layers.size() > 1 && r.layers.front().toMm - r.layers.front().fromMm < 0.3) {
        r.layers[1].fromMm = r.layers.front().fromMm;
        r.layers.erase(r.layers.begin());
    }
    for (std::size_t i = 1; i + 1 < r.layers.size();) {
        if (r.layers[i].toMm - r.layers[i].fromMm < 0.3) {
            r.layers[i - 1].toMm = r.layers[i + 1].toMm;
            r.layers.erase(r.layers.begin() + long(i), r.layers.begin() + long(i) + 2);
        } else ++i;
    }
    std::vector<double> layerSum(r.layers.size(), 0.0);
    std::vector<long> layerN(r.layers.size(), 0);
    DrillSimulator sim(bone, params);
    sim.setBurr(burr);
    const glm::dvec3 axis = -dir; // tip toward the target, handle back along the line
    const glm::dvec3 start = o.entry + (r.outerMm - 3.0) * dir;
    sim.reset({start, axis});
    const double dt = 1e-3, goal = r.innerMm - r.outerMm + 3.0 + o.pastInnerMm;
    bool touched = false;
    double holdUntil = -1.0;
    for (long k = 0; k * dt < o.limitS; ++k) {
        const double t = double(k) * dt;
        const double travel = std::min(o.speedMmS * t, goal + 2.0);
        const TickResult tr = sim.step({start + travel * dir, axis}, dt, true, 1.0);
        const double tip = glm::dot(tr.proxy.tip - o.entry, dir) - r.outerMm;
        const double f = glm::length(tr.force);
        if (!touched && tr.contact) touched = true, r.touchS = t;
        r.maxForceN = std::max(r.maxForceN, f);
        if (k % 10 == 0) r.samples.push_back({float(t), float(travel - 3.0), float(tip), float(f), tr.contact ? float(tr.hardness) : 0.0f});
        if (touched && !r.through)
            for (std::size_t l = 0; l < r.layers.size(); ++l)
                if (tip >= r.layers[l].fromMm && tip < r.layers[l].toMm) {
                    // The mean over the layer's inside (0.4 mm off each boundary, where the
                    // layers' forces blend as the burr's face crosses it), the peak over all of it.
                    const double in = std::min(0.4, 0.25 * (r.layers[l].toMm - r.layers[l].fromMm));
                    if (tip >= r.layers[l].fromMm + in && tip < r.layers[l].toMm - in) layerSum[l] += f, ++layerN[l];
                    r.layers[l].peakForceN = std::max(r.layers[l].peakForceN, f);
                    if (!r.layers[l].cortical && r.diploeS < 0) r.diploeS = t - r.touchS;
                }
        if (!r.through && tip >= r.innerMm - r.outerMm + o.pastInnerMm) {
            r.through = true;
            r.throughS = t - r.touchS;
            holdUntil = t + o.dwellS;
        }
        if (r.through && t >= holdUntil) break;
    }
    r.removedMm3 = sim.stats().removedMm3;
    for (std::size_t l = 0; l < r.layers.size(); ++l) r.layers[l].meanForceN = layerN[l] ? layerSum[l] / double(layerN[l]) : 0.0;
    return r;
}

std::string PlungeResult::summary() const {
    char b[256];
    std::string layersText;
    for (const PlungeLayer& l : layers) {
        std::snprintf(b, sizeof b, "%s%s %.1f-%.1f mm: mean %.2f N, peak %.2f N", layersText.empty() ? "" : "; ", l.name(), l.fromMm,
                      l.toMm, l.meanForceN, l.peakForceN);
        layersText += b;
    }
    if (diploeS >= 0) {
        std::snprintf(b, sizeof b, "; into the diploë after %.1f s", diploeS);
        layersText += b;
    }
    if (through)
        std::snprintf(b, sizeof b, "through both tables (%.1f mm of skull) in %.1f s from the first contact; peak force %.2f N; %.1f mm3 removed",
                      innerMm - outerMm, throughS, maxForceN, removedMm3);
    else
        std::snprintf(b, sizeof b, "stalled: %.1f mm into %.1f mm of skull after %.1f s; peak force %.2f N; %.1f mm3 removed",
                      samples.empty() ? 0.0 : double(samples.back().tipMm), innerMm - outerMm, samples.empty() ? 0.0 : double(samples.back().t),
                      maxForceN, removedMm3);
    return std::string(b) + (layersText.empty() ? "" : "\n  " + layersText);
}

std::string plungeSvg(const PlungeResult& r, const std::string& title) {
    // Left: force over the tip's depth (the skull shaded). Right: hand and tip depth over time
    // (a burr that keeps up with the hand is cutting; one that falls behind is held).
    const int W = 980, H = 380, T = 40, PW = 400, PH = 280, L1 = 60, L2 = 540;
    const double dmax = r.innerMm - r.outerMm + 2.0, fmax = std::max(0.5, r.maxForceN * 1.1);
    const double tmax = r.samples.empty() ? 1.0 : std::max(1.0, double(r.samples.back().t));
    auto X1 = [&](double d) { return L1 + std::clamp(d + 1.0, 0.0, dmax + 1.0) / (dmax + 1.0) * PW; };
    auto Y1 = [&](double f) { return T + PH - std::clamp(f, 0.0, fmax) / fmax * PH; };
    auto X2 = [&](double t) { return L2 + std::clamp(t, 0.0, tmax) / tmax * PW; };
    auto Y2 = [&](double d) { return T + std::clamp(d + 3.0, 0.0, dmax + 3.0) / (dmax + 3.0) * PH; }; // depth grows downward
    char b[96];
    std::ostringstream s;
    s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' font-family='sans-serif' font-size='12'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n<text x='" << L1 << "' y='22' font-size='14'>" << title << "</text>\n"
      << "<rect x='" << X1(0) << "' y='" << T << "' width='" << X1(r.innerMm - r.outerMm) - X1(0) << "' height='" << PH << "' fill='#f3ead8'/>\n";
    for (const PlungeLayer& l : r.layers) // cortical bone darker than the diploë
        if (l.cortical)
            s << "<rect x='" << X1(l.fromMm) << "' y='" << T << "' width='" << X1(l.toMm) - X1(l.fromMm) << "' height='" << PH << "' fill='#e2cfa6'/>\n";
    s
      << "<rect x='" << L2 << "' y='" << Y2(0) << "' width='" << PW << "' height='" << Y2(r.innerMm - r.outerMm) - Y2(0) << "' fill='#f3ead8'/>\n";
    for (int L : {L1, L2}) s << "<rect x='" << L << "' y='" << T << "' width='" << PW << "' height='" << PH << "' fill='none' stroke='#444'/>\n";
    for (int i = 0; i <= 4; ++i) {
        std::snprintf(b, sizeof b, "%.2f", fmax * i / 4.0);
        s << "<text x='" << L1 - 40 << "' y='" << Y1(fmax * i / 4.0) + 4 << "'>" << b << "</text>\n";
        std::snprintf(b, sizeof b, "%.0f", tmax * i / 4.0);
        s << "<text x='" << X2(tmax * i / 4.0) - 6 << "' y='" << T + PH + 16 << "'>" << b << "</text>\n";
    }
    for (int d = 0; d <= int(dmax); d += 2) {
        s << "<text x='" << X1(d) - 4 << "' y='" << T + PH + 16 << "'>" << d << "</text>\n";
        s << "<text x='" << L2 - 24 << "' y='" << Y2(d) + 4 << "'>" << d << "</text>\n";
    }
    s << "<text x='" << L1 + 40 << "' y='" << T + PH + 34 << "'>burr tip depth below the outer table (mm); cortical bone dark, diploë light</text>\n"
      << "<text x='" << L1 - 50 << "' y='" << T - 8 << "'>force N</text>\n"
      << "<text x='" << L2 + 120 << "' y='" << T + PH + 34 << "'>time (s)</text>\n"
      << "<text x='" << L2 - 30 << "' y='" << T - 8 << "'>depth mm: hand (grey), burr tip (red)</text>\n";
    s << "<polyline fill='none' stroke='#c0392b' stroke-width='1.5' points='";
    for (const PlungeSample& p : r.samples) s << X1(p.tipMm) << "," << Y1(p.forceN) << " ";
    s << "'/>\n<polyline fill='none' stroke='#888' stroke-width='3' points='";
    for (const PlungeSample& p : r.samples) s << X2(p.t) << "," << Y2(p.handMm) << " ";
    s << "'/>\n<polyline fill='none' stroke='#c0392b' stroke-width='1.5' points='";
    for (const PlungeSample& p : r.samples) s << X2(p.t) << "," << Y2(p.tipMm) << " ";
    s << "'/>\n</svg>\n";
    return s.str();
}

} // namespace trephine::drill
