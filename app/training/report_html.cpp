// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/training/report_html.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace trephine::training {
namespace {

std::string fmt(const char* f, double a) {
    char b[64];
    std::snprintf(b, sizeof b, f, a);
    return b;
}
std::string num(double v, int decimals) {
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", decimals, v);
    return b;
}

std::string svgUri(const std::string& svg) { return "data:image/svg+xml;base64," + base64(svg); }
std::string img(const std::string& uri, int w, int h, const std::string& alt) {
    return "<img src=\"" + uri + "\" width=\"" + std::to_string(w) + "\" height=\"" + std::to_string(h) + "\" alt=\"" + htmlEscape(alt) + "\">";
}

/// Score colour: red (0) → amber (50) → green (100).
std::string scoreColour(double s) {
    const double t = std::clamp(s / 100.0, 0.0, 1.0);
    int r, g, b;
    if (t < 0.5) {
        r = 230, g = int(90 + 250 * t), b = 80;
    } else {
        r = int(230 - 300 * (t - 0.5)), g = 215, b = int(80 + 40 * (t - 0.5));
    }
    char c[16];
    std::snprintf(c, sizeof c, "#%02x%02x%02x", std::clamp(r, 0, 255), std::clamp(g, 0, 255), std::clamp(b, 0, 255));
    return c;
}

/// The patient direction (LPS) a unit vector points most along, for the map's edges.
std::string directionName(const glm::dvec3& d) {
    const double ax = std::abs(d.x), ay = std::abs(d.y), az = std::abs(d.z);
    if (ax >= ay && ax >= az) return d.x > 0 ? "left" : "right";
    if (ay >= az) return d.y > 0 ? "posterior" : "anterior";
    return d.z > 0 ? "superior" : "inferior";
}

const char* kStyle = R"(<style>
body { font-family: sans-serif; background: #f7f7f5; color: #1d2329; margin: 18px; }
h1 { font-size: 22px; margin: 0 0 4px 0; } h2 { font-size: 17px; margin: 18px 0 6px 0; }
table { border-collapse: collapse; } td, th { padding: 3px 8px; border-bottom: 1px solid #d5d8dc; font-size: 13px; }
th { text-align: left; background: #e6e9ec; } td.num { text-align: right; }
.overall { font-size: 28px; font-weight: bold; } .muted { color: #68717a; font-size: 12px; }
.warn { color: #a33b20; }
</style>)";

std::string page(const std::string& title, const std::string& body) {
    return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + htmlEscape(title) + "</title>" + kStyle +
           "</head><body>\n" + body + "\n</body></html>\n";
}

std::string scoreTable(const ScoreCard& c) {
    std::ostringstream o;
    o << "<table><tr><th>Metric</th><th>This session</th><th>Reference</th><th>Score</th></tr>\n";
    for (const MetricScore& s : c.rows) {
        o << "<tr><td>" << htmlEscape(s.def.label) << "</td><td class=\"num\">" << htmlEscape(formatValue(s.def, s.value))
          << "</td><td class=\"num\">" << htmlEscape(s.reference ? formatValue(s.def, s.reference) : std::string("–")) << "</td>";
        if (s.score)
            o << "<td class=\"num\" bgcolor=\"" << scoreColour(*s.score) << "\" style=\"background-color:" << scoreColour(*s.score) << "\">"
              << num(*s.score, 0) << "</td>";
        else
            o << "<td class=\"num muted\">" << (s.def.better == Better::Unscored ? "not scored" : "no reference") << "</td>";
        o << "</tr>\n";
    }
    o << "</table>\n";
    return o.str();
}

const char* eventColour(const std::string& kind) {
    if (kind == "flap") return "#2e9e44";
    if (kind == "breach") return "#d62828";
    if (kind == "brain_contact") return "#8e44ad";
    if (kind == "burr") return "#1f6fb5";
    return "#7f8c8d";
}

/// What to do about a metric that scored low (for the report's "What to work on").
const char* adviceFor(const std::string& key) {
    static const std::pair<const char*, const char*> advice[] = {
        {"time_to_flap_s", "Cut the outline through all round, then lift the flap (F); a groove that is not through holds the flap."},
        {"removed_inside_mm3", "Cut the whole outline through both tables before lifting."},
        {"removed_outside_mm3", "Keep the burr's outer edge on the planned circle: bone outside the disc is lost for closure."},
        {"outline_mean_dev_mm", "Follow the planned circle (the dashed line on the map) more closely."},
        {"outline_max_dev_mm", "One stretch of the cut strays from the plan: see the ○ on the map."},
        {"outline_cut_deg", "Part of the circle is not cut through yet: go round again where the map shows bone."},
        {"breaches", "The burr went through the inner table into the cavity: lighter pressure and shallower passes as the inner table thins."},
        {"deepest_mm", "Stop deepening once the inner table gives way; finish the last layer with light passes."},
        {"brain_contacts_drilling", "The burr reached the brain while drilling: hold back at the inner table."},
        {"mean_force_n", "Press less: let the spinning burr cut; more force buys little speed and risks plunging."},
        {"p95_force_n", "Avoid force peaks: approach the bone gently and keep the pressure even."},
        {"time_above_force_s", "Too long above the force threshold: ease off and let the burr cut."},
        {"path_length_mm", "Economy of motion: fewer, deliberate passes."},
        {"idle_s", "Long pauses with the tool still: plan the next pass while drilling."},
        {"brain_peak_force_n", "Touch the brain more gently through the opening."},
        {"brain_max_displacement_mm", "Less indentation of the brain: a light touch is enough."},
    };
    for (const auto& [k, a] : advice)
        if (key == k) return a;
    return nullptr;
}

} // namespace

std::vector<std::pair<std::string, std::string>> feedback(const ScoreCard& card, int most) {
    std::vector<const MetricScore*> low;
    for (const MetricScore& m : card.rows)
        if (m.score && *m.score < 80.0 && adviceFor(m.def.key)) low.push_back(&m);
    // Lowest first; at equal scores safety metrics (weight 2) first, then measured problems before
    // metrics the session lacks (no outline at all is told by "Circle cut through: 0°").
    std::stable_sort(low.begin(), low.end(), [](const MetricScore* a, const MetricScore* b) {
        if (*a->score != *b->score) return *a->score < *b->score;
        if (a->def.weight != b->def.weight) return a->def.weight > b->def.weight;
        return bool(a->value) > bool(b->value);
    });
    std::vector<std::pair<std::string, std::string>> out;
    for (const MetricScore* m : low) {
        if (int(out.size()) >= most) break;
        out.push_back({m->def.label + " (" + formatValue(m->def, m->value) + ", reference " + formatValue(m->def, m->reference) + ")",
                       adviceFor(m->def.key)});
    }
    return out;
}

std::string base64(const std::string& in) {
    static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((in.size() + 2) / 3 * 4);
    std::size_t i = 0;
    for (; i + 2 < in.size(); i += 3) {
        const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8 | (unsigned char)in[i + 2];
        out += t[v >> 18 & 63], out += t[v >> 12 & 63], out += t[v >> 6 & 63], out += t[v & 63];
    }
    if (i + 1 == in.size()) {
        const unsigned v = (unsigned char)in[i] << 16;
        out += t[v >> 18 & 63], out += t[v >> 12 & 63], out += "==";
    } else if (i + 2 == in.size()) {
        const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8;
        out += t[v >> 18 & 63], out += t[v >> 12 & 63], out += t[v >> 6 & 63], out += '=';
    }
    return out;
}

std::string htmlEscape(const std::string& s) {
    std::string o;
    for (char c : s) {
        switch (c) {
        case '&': o += "&amp;"; break;
        case '<': o += "&lt;"; break;
        case '>': o += "&gt;"; break;
        case '"': o += "&quot;"; break;
        default: o += c;
        }
    }
    return o;
}

std::string formatValue(const MetricDef& d, const std::optional<double>& v) {
    if (!v || !std::isfinite(*v)) return "–";
    std::string s = num(*v, d.decimals);
    if (!d.unit.empty()) s += (d.unit == "°" ? "" : " ") + d.unit;
    return s;
}

std::string cutMapSvg(const SessionMetrics& m, int size) {
    const CutMap& c = m.map;
    std::ostringstream o;
    const double extent = std::max(1e-6, double(c.n) * c.cellMm); // mm across
    const double pad = 28, s = (double(size) - 2 * pad) / extent;  // px per mm
    auto X = [&](double a) { return pad + (a + 0.5 * extent) * s; };
    auto Y = [&](double b) { return pad + (0.5 * extent - b) * s; }; // v up: seen from outside the head
    o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << size << "\" height=\"" << size + 60 << "\" viewBox=\"0 0 " << size << ' '
      << size + 60 << "\">\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n";
    o << "<rect x=\"" << pad << "\" y=\"" << pad << "\" width=\"" << extent * s << "\" height=\"" << extent * s << "\" fill=\"#20262c\"/>\n";
    // Cells, row by row, runs of one colour merged (crisp edges: no seams between rows).
    auto colourOf = [&](int col, int row) -> const char* {
        const std::size_t i = std::size_t(row * c.n + col);
        if (i >= c.beforeMm.size() || c.beforeMm[i] < 1.0f) return nullptr; // no bone: background
        const float f = c.removedFraction(col, row);
        if (f >= 0.9f) return "#0d0f12";  // opened
        if (f >= 0.5f) return "#7a1c12";  // cut through
        if (f >= 0.25f) return "#d0582b"; // deep groove
        if (f >= 0.05f) return "#f0a35e"; // scratched
        return "#e3dccb"; // intact
    };
    o << "<g shape-rendering=\"crispEdges\">\n";
    for (int row = 0; row < c.n; ++row) {
        int col = 0;
        while (col < c.n) {
            const char* k = colourOf(col, row);
            int end = col + 1;
            while (end < c.n && colourOf(end, row) == k) ++end;
            if (k) {
                const glm::dvec2 p = c.cellCentre(col, row);
                o << "<rect x=\"" << num(X(p.x - 0.5 * c.cellMm), 1) << "\" y=\"" << num(Y(p.y + 0.5 * c.cellMm), 1) << "\" width=\""
                  << num(double(end - col) * c.cellMm * s + 0.3, 1) << "\" height=\"" << num(c.cellMm * s + 1.0, 1) << "\" fill=\"" << k
                  << "\"/>\n";
            }
            col = end;
        }
    }
    o << "</g>\n";
    // The planned disc.
    o << "<circle cx=\"" << num(X(0), 1) << "\" cy=\"" << num(Y(0), 1) << "\" r=\"" << num(c.radiusMm * s, 1)
      << "\" fill=\"none\" stroke=\"#19b5c8\" stroke-width=\"2\" stroke-dasharray=\"6 4\"/>\n";
    o << "<circle cx=\"" << num(X(0), 1) << "\" cy=\"" << num(Y(0), 1) << "\" r=\"2.5\" fill=\"#19b5c8\"/>\n";
    // The cut's outline (breaks where uncut).
    std::string path;
    bool pen = false;
    for (int d = 0; d <= 360 && c.outlineMm.size() == 360; ++d) {
        const float r = c.outlineMm[std::size_t(d % 360)];
        if (!std::isfinite(r)) {
            pen = false;
            continue;
        }
        const double th = double(d) * M_PI / 180.0;
        path += (pen ? " L" : " M") + num(X(r * std::cos(th)), 1) + " " + num(Y(r * std::sin(th)), 1);
        pen = true;
    }
    if (!path.empty()) o << "<path d=\"" << path << "\" fill=\"none\" stroke=\"#ffd23f\" stroke-width=\"2\"/>\n";
    // Where it strays most.
    if (m.outlineMaxDevMm) {
        const glm::dvec3 d = m.outlineMaxDevAt - c.centre;
        o << "<circle cx=\"" << num(X(glm::dot(d, c.u)), 1) << "\" cy=\"" << num(Y(glm::dot(d, c.v)), 1)
          << "\" r=\"6\" fill=\"none\" stroke=\"#ff3fb4\" stroke-width=\"2.5\"/>\n";
    }
    // Breaches.
    for (const Breach& b : m.breaches) {
        const glm::dvec3 d = b.at - c.centre;
        const double x = X(glm::dot(d, c.u)), y = Y(glm::dot(d, c.v));
        o << "<path d=\"M" << num(x - 6, 1) << ' ' << num(y - 6, 1) << " L" << num(x + 6, 1) << ' ' << num(y + 6, 1) << " M" << num(x - 6, 1)
          << ' ' << num(y + 6, 1) << " L" << num(x + 6, 1) << ' ' << num(y - 6, 1) << "\" stroke=\"#ff2020\" stroke-width=\"3\"/>\n";
    }
    // Orientation and scale.
    const double right = pad + extent * s, bottom = pad + extent * s;
    o << "<text x=\"" << num(right, 1) << "\" y=\"" << num(bottom + 14, 1) << "\" font-size=\"11\" font-family=\"sans-serif\" fill=\"#333\" "
      << "text-anchor=\"end\">" << directionName(c.u) << " →</text>\n";
    o << "<text x=\"" << num(X(0), 1) << "\" y=\"" << pad - 8 << "\" font-size=\"11\" font-family=\"sans-serif\" fill=\"#333\" text-anchor=\"middle\">↑ "
      << directionName(c.v) << "</text>\n";
    const double bar = 10.0 * s;
    o << "<path d=\"M" << pad << ' ' << num(bottom + 10, 1) << " h" << num(bar, 1) << "\" stroke=\"#333\" stroke-width=\"3\"/>"
      << "<text x=\"" << pad + bar + 6 << "\" y=\"" << num(bottom + 14, 1) << "\" font-size=\"11\" font-family=\"sans-serif\">10 mm</text>\n";
    const double ly = bottom + 30;
    o << "<text x=\"" << pad << "\" y=\"" << num(ly, 1) << "\" font-size=\"11\" font-family=\"sans-serif\" fill=\"#333\">"
      << "<tspan fill=\"#19b5c8\">- - planned disc</tspan>   <tspan fill=\"#c9a000\">— cut outline</tspan>   "
      << "<tspan fill=\"#ff3fb4\">○ largest deviation</tspan>   <tspan fill=\"#ff2020\">✕ dura breach</tspan></text>\n";
    o << "<text x=\"" << pad << "\" y=\"" << num(ly + 15, 1) << "\" font-size=\"11\" font-family=\"sans-serif\" fill=\"#333\">"
      << "bone: <tspan fill=\"#b8ae95\">■ intact</tspan> <tspan fill=\"#f0a35e\">■ scratched</tspan> <tspan fill=\"#d0582b\">■ grooved</tspan> "
      << "<tspan fill=\"#7a1c12\">■ cut through</tspan> <tspan fill=\"#0d0f12\">■ opened</tspan></text>\n";
    o << "<text x=\"" << pad << "\" y=\"" << num(ly + 30, 1) << "\" font-size=\"11\" font-family=\"sans-serif\" fill=\"#68717a\">"
      << "seen from outside the head, along the disc's axis</text>\n";
    o << "</svg>\n";
    return o.str();
}

std::string timelineSvg(const SessionMetrics& m, int w, int h) {
    std::ostringstream o;
    const double l = 52, r = 62, t = 16, b = 34;
    const double pw = w - l - r, ph = h - t - b;
    const double T = std::max(1e-6, m.durationS);
    double fmax = 0.5, vmax = 1.0;
    for (float f : m.seriesForceN) fmax = std::max(fmax, double(f));
    for (float v : m.seriesRemovedMm3) vmax = std::max(vmax, double(v));
    fmax = std::ceil(fmax * 2.0) / 2.0;
    auto X = [&](double x) { return l + x / T * pw; };
    auto YF = [&](double f) { return t + ph - f / fmax * ph; };
    auto YV = [&](double v) { return t + ph - v / vmax * ph; };
    o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h << "\" viewBox=\"0 0 " << w << ' ' << h << "\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n"
      << "<rect x=\"" << l << "\" y=\"" << t << "\" width=\"" << pw << "\" height=\"" << ph << "\" fill=\"#fafbfc\" stroke=\"#c8cdd2\"/>\n";
    // Events first (under the curves).
    for (const Event& e : m.events) {
        const double x = X(e.t);
        o << "<line x1=\"" << num(x, 1) << "\" y1=\"" << t << "\" x2=\"" << num(x, 1) << "\" y2=\"" << t + ph << "\" stroke=\"" << eventColour(e.kind)
          << "\" stroke-width=\"1.5\" opacity=\"0.8\"><title>" << htmlEscape(e.text) << "</title></line>\n";
    }
    // Curves (at most ~1600 points each).
    const std::size_t n = m.seriesT.size(), every = std::max<std::size_t>(1, n / 1600);
    std::string pf, pv;
    for (std::size_t i = 0; i < n; i += every) {
        float f = 0;
        for (std::size_t k = i; k < std::min(n, i + every); ++k) f = std::max(f, m.seriesForceN[k]);
        pf += (pf.empty() ? "M" : " L") + num(X(m.seriesT[i]), 1) + " " + num(YF(f), 1);
        pv += (pv.empty() ? "M" : " L") + num(X(m.seriesT[i]), 1) + " " + num(YV(m.seriesRemovedMm3[i]), 1);
    }
    if (!pf.empty()) o << "<path d=\"" << pf << "\" fill=\"none\" stroke=\"#d1495b\" stroke-width=\"1.2\"/>\n";
    if (!pv.empty()) o << "<path d=\"" << pv << "\" fill=\"none\" stroke=\"#30638e\" stroke-width=\"2\"/>\n";
    // Axes.
    for (int k = 0; k <= 4; ++k) {
        const double f = fmax * k / 4, v = vmax * k / 4;
        o << "<text x=\"" << l - 6 << "\" y=\"" << num(YF(f) + 4, 1) << "\" font-size=\"10\" font-family=\"sans-serif\" fill=\"#d1495b\" text-anchor=\"end\">"
          << num(f, 1) << "</text>";
        o << "<text x=\"" << l + pw + 6 << "\" y=\"" << num(YV(v) + 4, 1) << "\" font-size=\"10\" font-family=\"sans-serif\" fill=\"#30638e\">"
          << num(v, 0) << "</text>\n";
    }
    const double tick = T > 300 ? 60 : T > 120 ? 30 : T > 40 ? 10 : T > 10 ? 5 : 1;
    for (double x = 0; x <= T + 1e-9; x += tick)
        o << "<text x=\"" << num(X(x), 1) << "\" y=\"" << t + ph + 14 << "\" font-size=\"10\" font-family=\"sans-serif\" text-anchor=\"middle\">"
          << num(x, 0) << "</text>";
    o << "\n<text x=\"" << l + pw / 2 << "\" y=\"" << h - 4 << "\" font-size=\"11\" font-family=\"sans-serif\" text-anchor=\"middle\">session time (s)"
      << "   <tspan fill=\"#d1495b\">— force (N, the most in each 0.1 s)</tspan>   <tspan fill=\"#30638e\">— bone removed (mm³)</tspan>"
      << "   <tspan fill=\"#2e9e44\">| flap</tspan> <tspan fill=\"#d62828\">| breach</tspan> <tspan fill=\"#8e44ad\">| brain</tspan>"
      << " <tspan fill=\"#1f6fb5\">| burr</tspan> <tspan fill=\"#7f8c8d\">| lift failed</tspan></text>\n</svg>\n";
    return o.str();
}

std::string reportHtml(const ReportPage& p) {
    const SessionMetrics& m = *p.metrics;
    std::ostringstream o;
    o << "<h1>Craniotomy session " << htmlEscape(p.started) << "</h1>\n<p class=\"muted\">Case " << htmlEscape(p.caseName)
      << (p.trajectoryName.empty() ? "" : " · trajectory " + htmlEscape(p.trajectoryName)) << " · session " << htmlEscape(p.sessionId)
      << " · burr " << htmlEscape(m.burr) << " · " << num(m.durationS, 1) << " s</p>\n";
    if (p.card.overall)
        o << "<p><span class=\"overall\" style=\"color:" << scoreColour(*p.card.overall) << "\">" << num(*p.card.overall, 0)
          << "</span> <span>/ 100 overall, against the reference: " << htmlEscape(p.card.referenceLabel) << "</span></p>\n";
    else
        o << "<p class=\"warn\">Not scored: the case has no reference session (mark one in Simulation ▸ History, or "
             "<code>trephine sim reference</code>). The raw values follow.</p>\n";
    o << "<p>" << (m.flapLifted ? "The bone flap came away after " + num(*m.timeToFlapS, 1) + " s." : std::string("The flap was not lifted."))
      << ' ' << (m.breaches.empty() ? std::string("No dura breach.") : std::to_string(m.breaches.size()) + " dura breach(es), the deepest " +
                                                                            num(std::max_element(m.breaches.begin(), m.breaches.end(),
                                                                                                 [](const Breach& a, const Breach& b) { return a.depthMm < b.depthMm; })
                                                                                    ->depthMm,
                                                                                1) +
                                                                            " mm.")
      << (m.brainContactsDrilling ? " The burr touched the brain " + std::to_string(m.brainContactsDrilling) + " time(s) while drilling." : "")
      << "</p>\n";
    for (const std::string& n : p.notes) o << "<p class=\"muted\">" << htmlEscape(n) << "</p>\n";
    const auto work = feedback(p.card, 3);
    if (!work.empty()) {
        o << "<h2>What to work on</h2>\n<ul>\n";
        for (const auto& [what, advice] : work) o << "<li><b>" << htmlEscape(what) << "</b>: " << htmlEscape(advice) << "</li>\n";
        o << "</ul>\n";
    } else if (p.card.overall) {
        o << "<p>Every scored metric at 80 or better against the reference.</p>\n";
    }
    o << "<h2>Scores</h2>\n" << scoreTable(p.card);
    o << "<p class=\"muted\">Score per metric x against the reference r: lower is better: 100·clamp(1 − max(0, x − r) / max(|r|, floor), 0, 1) "
         "(100 at the reference or better, 0 at twice it); higher is better: 100·clamp(x / r, 0, 1). A metric this session lacks "
         "scores 0; overall: the weighted mean (breaches, cavity depth, brain contacts and bone outside the disc weigh 2).</p>\n";
    o << "<h2>The cut, seen from outside</h2>\n<table><tr><td>" << img(svgUri(cutMapSvg(m)), 440, 500, "map of the cut") << "</td><td>";
    o << "<p>Planned disc: radius " << num(m.map.radiusMm, 1) << " mm.</p>";
    if (m.outlineMaxDevMm)
        o << "<p>Outline: cut through over " << num(m.outlineCutDeg, 0) << "° of the circle; off the planned circle by " << num(*m.outlineMeanDevMm, 2)
          << " mm on average, " << num(*m.outlineMaxDevMm, 2) << " mm at most (at " << num(m.outlineMaxDevDeg, 0) << "°, ○ on the map).</p>";
    else
        o << "<p>The bone is not cut through anywhere around the disc yet: no outline.</p>";
    o << "<p>Bone removed: " << num(m.removedInsideMm3, 0) << " mm³ inside the disc, " << num(m.removedOutsideMm3, 0) << " mm³ outside"
      << (m.flapLifted ? " (the flap: " + num(m.flapMm3, 0) + " mm³)" : std::string()) << ".</p>";
    for (const Breach& b : m.breaches)
        o << "<p class=\"warn\">✕ Breach at " << num(b.startS, 1) << " s: " << num(b.depthMm, 1) << " mm into the cavity, at " << num(b.angleDeg, 0)
          << "°, " << num(b.radiusMm, 1) << " mm from the centre.</p>";
    o << "</td></tr></table>\n<h2>Over time</h2>\n" << img(svgUri(timelineSvg(m)), 860, 280, "force and removal over time") << "\n";
    if (!m.events.empty()) {
        o << "<table><tr><th>Time</th><th>Event</th></tr>";
        for (const Event& e : m.events)
            o << "<tr><td class=\"num\">" << num(e.t, 2) << " s</td><td style=\"color:" << eventColour(e.kind) << "\">" << htmlEscape(e.text) << "</td></tr>";
        o << "</table>\n";
    }
    o << "<h2>Snapshots</h2>\n";
    if (p.snapshots.empty())
        o << "<p class=\"muted\">" << htmlEscape(p.snapshotNote.empty() ? "No snapshots." : p.snapshotNote) << "</p>\n";
    else {
        o << "<table><tr>";
        for (const Snapshot& s : p.snapshots)
            o << "<td>" << img("data:image/png;base64," + base64(s.png), 320, 240, s.label) << "<br>" << htmlEscape(s.label) << "</td>";
        o << "</tr></table>\n";
    }
    if (m.brainTouched && m.brainSource == "live")
        o << "<p class=\"muted\">The brain touch's numbers are the session's own (its FEM as it ran live); the rest is recomputed by "
             "replaying the recording.</p>\n";
    o << "<p class=\"muted\">Breach: the burr more than " << num(m.params.breachMm, 1) << " mm past the inner table; force threshold "
      << num(m.params.forceThresholdN, 1) << " N; idle: 0.1 s windows slower than " << num(m.params.idleSpeedMmS, 1)
      << " mm/s removing no bone. Metrics are recomputed from the recording by a deterministic replay.</p>\n";
    return page("Session " + p.sessionId + " – " + p.caseName, o.str());
}

namespace {
const std::vector<std::string> kTrendKeys = {"overall", "time_to_flap_s", "removed_outside_mm3", "outline_mean_dev_mm", "breaches",
                                             "p95_force_n", "path_length_mm", "idle_s"};

std::optional<double> valueOf(const HistoryEntry& e, const std::string& key, const Reference* ref) {
    if (!e.metrics) return std::nullopt;
    if (key == "overall") return ref ? scoreSession(*e.metrics, &ref->metrics, ref->label).overall : std::nullopt;
    const auto v = e.metrics->values();
    const auto it = v.find(key);
    return it == v.end() ? std::nullopt : it->second;
}
} // namespace

std::string trendSvg(const std::vector<HistoryEntry>& sessions, const std::string& key, const Reference* ref, int w, int h) {
    std::vector<std::pair<int, double>> pts;
    int idx = 0;
    for (const HistoryEntry& e : sessions) {
        if (e.state != HistoryEntry::State::Complete) continue;
        ++idx;
        if (const auto v = valueOf(e, key, ref)) pts.push_back({idx, *v});
    }
    const MetricDef* d = metricDef(key);
    const std::string label = key == "overall" ? "Overall score" : d ? d->label + (d->unit.empty() ? "" : " (" + d->unit + ")") : key;
    std::optional<double> refValue;
    if (ref && key != "overall") {
        const auto rv = ref->metrics.values();
        if (const auto it = rv.find(key); it != rv.end()) refValue = it->second;
    }
    double lo = 0, hi = key == "overall" ? 100 : 1e-6;
    for (const auto& p : pts) hi = std::max(hi, p.second);
    if (refValue) hi = std::max(hi, *refValue);
    if (key != "overall") hi = std::max(hi * 1.1, d && d->decimals == 0 ? 1.0 : 0.1); // an axis even when every value is 0
    const double l = 46, r = 10, t = 22, b = 24, pw = w - l - r, ph = h - t - b;
    const int n = std::max(2, idx);
    auto X = [&](double i) { return l + (i - 1) / double(n - 1) * pw; };
    auto Y = [&](double v) { return t + ph - (v - lo) / std::max(1e-9, hi - lo) * ph; };
    std::ostringstream o;
    o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h << "\" viewBox=\"0 0 " << w << ' ' << h << "\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/><text x=\"" << l << "\" y=\"14\" font-size=\"12\" font-family=\"sans-serif\" font-weight=\"bold\">"
      << htmlEscape(label) << "</text>\n<rect x=\"" << l << "\" y=\"" << t << "\" width=\"" << pw << "\" height=\"" << ph
      << "\" fill=\"#fafbfc\" stroke=\"#c8cdd2\"/>\n";
    for (int k = 0; k <= 2; ++k)
        o << "<text x=\"" << l - 4 << "\" y=\"" << num(Y(lo + (hi - lo) * k / 2) + 4, 1) << "\" font-size=\"10\" font-family=\"sans-serif\" text-anchor=\"end\">"
          << num(lo + (hi - lo) * k / 2, hi - lo < 10 ? 1 : 0) << "</text>";
    for (int i = 1; i <= idx; ++i)
        o << "<text x=\"" << num(X(i), 1) << "\" y=\"" << t + ph + 14 << "\" font-size=\"10\" font-family=\"sans-serif\" text-anchor=\"middle\">" << i << "</text>";
    if (refValue)
        o << "\n<line x1=\"" << l << "\" x2=\"" << l + pw << "\" y1=\"" << num(Y(*refValue), 1) << "\" y2=\"" << num(Y(*refValue), 1)
          << "\" stroke=\"#2e9e44\" stroke-dasharray=\"5 4\"/><text x=\"" << l + pw - 2 << "\" y=\"" << num(Y(*refValue) - 3, 1)
          << "\" font-size=\"10\" font-family=\"sans-serif\" fill=\"#2e9e44\" text-anchor=\"end\">reference</text>";
    std::string path;
    for (const auto& [i, v] : pts) path += (path.empty() ? "M" : " L") + num(X(i), 1) + " " + num(Y(v), 1);
    if (!path.empty()) o << "\n<path d=\"" << path << "\" fill=\"none\" stroke=\"#30638e\" stroke-width=\"2\"/>";
    for (const auto& [i, v] : pts) o << "<circle cx=\"" << num(X(i), 1) << "\" cy=\"" << num(Y(v), 1) << "\" r=\"3.5\" fill=\"#30638e\"/>";
    if (pts.empty()) o << "<text x=\"" << l + pw / 2 << "\" y=\"" << t + ph / 2 << "\" font-size=\"11\" font-family=\"sans-serif\" text-anchor=\"middle\" fill=\"#68717a\">no values</text>";
    o << "\n</svg>\n";
    return o.str();
}

std::string historyHtml(const std::string& caseName, const std::vector<HistoryEntry>& sessions, const Reference* ref) {
    std::ostringstream o;
    o << "<h1>Training history – " << htmlEscape(caseName) << "</h1>\n<p class=\"muted\">"
      << (ref ? "Scored against the reference: " + htmlEscape(ref->label) : std::string("The case has no reference session: nothing is scored."))
      << "</p>\n<table><tr><th>#</th><th>Session</th><th>State</th><th>Burr</th><th>Overall</th><th>Time to flap</th><th>Outside disc</th>"
         "<th>Outline dev.</th><th>Breaches</th><th>Path</th></tr>\n";
    int idx = 0;
    for (const HistoryEntry& e : sessions) {
        const bool ok = e.state == HistoryEntry::State::Complete;
        o << "<tr><td>" << (ok ? std::to_string(++idx) : std::string()) << "</td><td>" << htmlEscape(e.started.empty() ? e.id : e.started)
          << "<br><span class=\"muted\">" << htmlEscape(e.id) << "</span></td><td" << (ok ? "" : " class=\"warn\"") << ">" << e.stateText();
        if (!ok) o << "<br><span class=\"muted\">" << htmlEscape(e.problem) << "</span></td><td colspan=\"7\"></td></tr>\n";
        else {
            const auto overall = valueOf(e, "overall", ref);
            o << "</td><td>" << htmlEscape(e.burr) << "</td>";
            if (overall)
                o << "<td class=\"num\" bgcolor=\"" << scoreColour(*overall) << "\" style=\"background-color:" << scoreColour(*overall) << "\">"
                  << num(*overall, 0) << "</td>";
            else
                o << "<td class=\"num muted\">–</td>";
            for (const char* k : {"time_to_flap_s", "removed_outside_mm3", "outline_mean_dev_mm", "breaches", "path_length_mm"})
                o << "<td class=\"num\">" << htmlEscape(formatValue(*metricDef(k), valueOf(e, k, ref))) << "</td>";
            o << "</tr>\n";
        }
    }
    o << "</table>\n<h2>Trends</h2>\n<table>";
    for (std::size_t i = 0; i < kTrendKeys.size(); ++i) {
        if (i % 2 == 0) o << "<tr>";
        o << "<td>" << img(svgUri(trendSvg(sessions, kTrendKeys[i], ref)), 400, 170, kTrendKeys[i]) << "</td>";
        if (i % 2 == 1) o << "</tr>\n";
    }
    o << "</table>\n";
    return page("History – " + caseName, o.str());
}

std::string compareHtml(const std::string& caseName, const HistoryEntry& a, const HistoryEntry& b, const Reference* ref) {
    std::ostringstream o;
    o << "<h1>Two sessions side by side – " << htmlEscape(caseName) << "</h1>\n";
    if (!a.metrics || !b.metrics) {
        o << "<p class=\"warn\">" << htmlEscape((a.metrics ? b : a).id) << " cannot be compared: " << htmlEscape((a.metrics ? b : a).problem) << "</p>";
        return page("Compare", o.str());
    }
    const ScoreCard ca = scoreSession(*a.metrics, ref ? &ref->metrics : nullptr, ref ? ref->label : ""),
                    cb = scoreSession(*b.metrics, ref ? &ref->metrics : nullptr, ref ? ref->label : "");
    o << "<table><tr><th>Metric</th><th>" << htmlEscape(a.started) << "</th><th>" << htmlEscape(b.started) << "</th><th>Change</th></tr>\n";
    if (ca.overall && cb.overall)
        o << "<tr><td><b>Overall score</b></td><td class=\"num\">" << num(*ca.overall, 0) << "</td><td class=\"num\">" << num(*cb.overall, 0)
          << "</td><td class=\"num\">" << fmt("%+.0f", *cb.overall - *ca.overall) << "</td></tr>\n";
    for (std::size_t i = 0; i < ca.rows.size(); ++i) {
        const MetricScore &x = ca.rows[i], &y = cb.rows[i];
        std::string change = "–";
        if (x.value && y.value) {
            double dv = *y.value - *x.value;
            if (std::abs(dv) < 0.5 * std::pow(10.0, -x.def.decimals)) dv = 0; // no change at the shown precision
            const bool better = x.def.better == Better::Lower ? dv < 0 : x.def.better == Better::Higher ? dv > 0 : false;
            const bool worse = x.def.better == Better::Lower ? dv > 0 : x.def.better == Better::Higher ? dv < 0 : false;
            change = std::string("<span style=\"color:") + (better ? "#2e9e44" : worse ? "#d62828" : "#333") + "\">" + (dv >= 0 ? "+" : "") +
                     num(dv, x.def.decimals) + "</span>";
        }
        o << "<tr><td>" << htmlEscape(x.def.label) << "</td><td class=\"num\">" << htmlEscape(formatValue(x.def, x.value)) << "</td><td class=\"num\">"
          << htmlEscape(formatValue(y.def, y.value)) << "</td><td class=\"num\">" << change << "</td></tr>\n";
    }
    o << "</table>\n<table><tr><td>" << img(svgUri(cutMapSvg(*a.metrics, 400)), 400, 460, "map A") << "<br>" << htmlEscape(a.started) << "</td><td>"
      << img(svgUri(cutMapSvg(*b.metrics, 400)), 400, 460, "map B") << "<br>" << htmlEscape(b.started) << "</td></tr></table>\n";
    return page("Compare " + a.id + " and " + b.id, o.str());
}

} // namespace trephine::training
