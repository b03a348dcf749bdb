// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/session/quality_governor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <sstream>

#include "simulation/common/error.h"

namespace trephine::session {

void validate(const TradeTable& t) {
    if (t.component.empty()) throw Error("trade table: no component name");
    if (t.points.empty()) throw Error("trade table " + t.component + ": no settings");
    if (!(t.pixels > 0) || !std::isfinite(t.pixels))
        throw Error("trade table " + t.component + ": pixel count " + std::to_string(t.pixels) + " is not a positive number");
    if (!std::isfinite(t.fixedMs) || t.fixedMs < 0)
        throw Error("trade table " + t.component + ": fixed cost " + std::to_string(t.fixedMs) + " ms is not a finite non-negative time");
    for (std::size_t i = 0; i < t.points.size(); ++i) {
        const TradePoint& p = t.points[i];
        const std::string where = "trade table " + t.component + ", setting " + std::to_string(i) +
                                  (p.label.empty() ? std::string() : " (" + p.label + ")");
        if (!std::isfinite(p.costMs) || p.costMs < 0) throw Error(where + ": cost " + std::to_string(p.costMs) + " ms is not a finite non-negative time");
        if (std::isnan(p.errorDb)) throw Error(where + ": error is not a number");
    }
}

double errorAt(const TradeTable& t, const TradePoint& p, double pixels) {
    double e = p.errorDb;
    if (!std::isnan(p.errorDb4x) && pixels > 0 && t.pixels > 0) {
        const double a = std::clamp(std::log(pixels / t.pixels) / std::log(4.0), 0.0, 2.0);
        const double lo = std::min(p.errorDb, t.convergedDb), hi = std::min(p.errorDb4x, t.convergedDb);
        e = lo + (hi - lo) * a;
    }
    return std::min(e, t.convergedDb);
}

std::vector<int> paretoFront(const TradeTable& t, double pixels) {
    std::vector<int> order(t.points.size());
    std::iota(order.begin(), order.end(), 0);
    const auto db = [&](int i) { return errorAt(t, t.points[std::size_t(i)], pixels); };
    // Cost ascending; at equal cost the more accurate first (it dominates the others).
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
        const double ca = t.points[std::size_t(a)].costMs, cb = t.points[std::size_t(b)].costMs;
        return ca != cb ? ca < cb : db(a) > db(b);
    });
    std::vector<int> front;
    double best = -std::numeric_limits<double>::infinity();
    for (int i : order)
        if (db(i) > best) { // strictly better than everything cheaper: on the front
            front.push_back(i);
            best = db(i);
        }
    return front;
}

TradeTable interpolated(const TradeTable& t, int between, const std::string& knob) {
    TradeTable out = t;
    if (between < 1) return out;
    // Groups of points equal in every knob but `knob` (and not interpolated already).
    std::map<std::map<std::string, double>, std::vector<int>> groups;
    for (std::size_t i = 0; i < t.points.size(); ++i) {
        const TradePoint& p = t.points[i];
        const auto k = p.knobs.find(knob);
        if (k == p.knobs.end() || !(k->second > 0) || p.knobs.count("interpolated")) continue;
        auto rest = p.knobs;
        rest.erase(knob);
        groups[rest].push_back(int(i));
    }
    for (auto& [rest, idx] : groups) {
        std::sort(idx.begin(), idx.end(), [&](int a, int b) { return t.points[std::size_t(a)].knobs.at(knob) < t.points[std::size_t(b)].knobs.at(knob); });
        for (std::size_t j = 0; j + 1 < idx.size(); ++j) {
            const TradePoint& a = t.points[std::size_t(idx[j])];
            const TradePoint& b = t.points[std::size_t(idx[j + 1])];
            const double sa = a.knobs.at(knob), sb = b.knobs.at(knob);
            if (!(sb > sa)) continue;
            for (int m = 1; m <= between; ++m) {
                const double f = double(m) / double(between + 1);
                const double s = sa * std::pow(sb / sa, f);
                const double g = (1.0 / s - 1.0 / sa) / (1.0 / sb - 1.0 / sa); // 0 at a, 1 at b, in 1/s
                const double h = std::log(s / sa) / std::log(sb / sa);          // 0 at a, 1 at b, in log s
                TradePoint p;
                p.knobs = a.knobs;
                p.knobs[knob] = s;
                p.knobs["interpolated"] = 1;
                p.costMs = a.costMs + g * (b.costMs - a.costMs);
                const double ea = std::min(a.errorDb, t.convergedDb), eb = std::min(b.errorDb, t.convergedDb);
                p.errorDb = ea + h * (eb - ea);
                if (!std::isnan(a.errorDb4x) && !std::isnan(b.errorDb4x)) {
                    const double fa = std::min(a.errorDb4x, t.convergedDb), fb = std::min(b.errorDb4x, t.convergedDb);
                    p.errorDb4x = fa + h * (fb - fa);
                }
                // The label: the measured one with the value replaced where it leads ("1.50 mm…").
                char v[32], va[32];
                std::snprintf(v, sizeof v, "%.2f", s);
                std::snprintf(va, sizeof va, "%.2f", sa);
                p.label = a.label.rfind(va, 0) == 0 ? std::string(v) + a.label.substr(std::strlen(va)) : a.label + " at " + knob + " " + v;
                p.label += " (interpolated)";
                out.points.push_back(std::move(p));
            }
        }
    }
    return out;
}

double mixPsnr(const std::vector<double>& db, const std::vector<double>& weights) {
    double w = 0, mse = 0;
    for (std::size_t i = 0; i < db.size(); ++i) {
        const double wi = i < weights.size() ? weights[i] : 1.0;
        if (wi <= 0) continue;
        w += wi;
        mse += wi * std::pow(10.0, -db[i] / 10.0);
    }
    if (w <= 0) return std::numeric_limits<double>::infinity();
    return -10.0 * std::log10(mse / w);
}

void QualityGovernor::setTables(std::vector<TradeTable> tables) {
    for (const TradeTable& t : tables) validate(t);
    for (std::size_t i = 0; i < tables.size(); ++i)
        for (std::size_t j = i + 1; j < tables.size(); ++j)
            if (tables[i].component == tables[j].component) throw Error("trade tables: component " + tables[i].component + " given twice");
    m_tables.clear();
    for (const TradeTable& t : tables) m_tables.push_back(interpolated(t, m_between));
    m_current.clear();
    m_currentComponents.clear();
    m_overrun.clear();
    m_firstOverrun.clear();
    m_lastObserved.clear();
}

const TradeTable* QualityGovernor::table(const std::string& component) const {
    for (const TradeTable& t : m_tables)
        if (t.component == component) return &t;
    return nullptr;
}

void QualityGovernor::setBudgetMs(double ms) {
    if (!(ms > 0)) throw Error("quality budget " + std::to_string(ms) + " ms: must be a positive time (or best still image)");
    m_budgetMs = ms;
}

void QualityGovernor::setSpeedAccuracy(double s) {
    if (!(s >= 0 && s <= 1)) throw Error("speed/accuracy " + std::to_string(s) + ": must lie in [0, 1]");
    m_speedAccuracy = s;
}

double scaledCost(const TradeTable& t, double costMs, double pixels) {
    if (!(pixels > 0)) return costMs;
    const double fixed = std::min(t.fixedMs, costMs);
    return fixed + (costMs - fixed) * pixels / t.pixels;
}

double QualityGovernor::predictedMs(const std::vector<ComponentDemand>& demands, const std::vector<int>& point) const {
    double ms = 0;
    for (std::size_t d = 0; d < demands.size(); ++d) {
        const TradeTable* t = table(demands[d].component);
        if (!t || point[d] < 0) continue;
        ms += scaledCost(*t, t->points[std::size_t(point[d])].costMs, demands[d].pixels);
    }
    return ms * m_scale;
}

GovernorChoice QualityGovernor::chooseFor(const std::vector<ComponentDemand>& demands, double budgetMs) const {
    GovernorChoice c;
    c.budgetMs = budgetMs;
    const std::size_t n = demands.size();
    c.point.assign(n, -1);
    for (const ComponentDemand& d : demands) c.component.push_back(d.component);
    // Each demand's front, with its costs (scaled to the demanded pixels and by the feedback) and errors.
    std::vector<std::vector<int>> fronts(n);
    std::vector<std::vector<double>> cost(n), db(n);
    std::vector<double> weights(n, 0.0);
    std::vector<std::string> missing;
    for (std::size_t d = 0; d < n; ++d) {
        const TradeTable* t = table(demands[d].component);
        if (!t) {
            missing.push_back(demands[d].component);
            continue;
        }
        for (int i : paretoFront(*t, demands[d].pixels)) {
            fronts[d].push_back(i);
            cost[d].push_back(scaledCost(*t, t->points[std::size_t(i)].costMs, demands[d].pixels) * m_scale);
            db[d].push_back(errorAt(*t, t->points[std::size_t(i)], demands[d].pixels));
        }
        weights[d] = demands[d].weight;
    }
    // Exhaustive over the product of the fronts, pruned by cost (fronts are a few to a few tens
    // of points, a frame has one to three components). Track the best fitting and the cheapest.
    std::vector<std::size_t> k(n, 0), bestK(n, 0);
    double bestDb = -std::numeric_limits<double>::infinity(), bestCost = std::numeric_limits<double>::infinity();
    bool found = false;
    std::vector<double> mixDb(n, 0.0);
    const auto visit = [&](auto&& self, std::size_t d, double sum) -> void {
        if (sum > budgetMs) return; // costs are non-negative: nothing deeper fits
        if (d == n) {
            for (std::size_t e = 0; e < n; ++e) mixDb[e] = fronts[e].empty() ? 0.0 : db[e][k[e]];
            std::vector<double> w = weights;
            for (std::size_t e = 0; e < n; ++e)
                if (fronts[e].empty()) w[e] = 0;
            const double m = mixPsnr(mixDb, w);
            if (!found || m > bestDb + 1e-9 || (std::abs(m - bestDb) <= 1e-9 && sum < bestCost)) {
                found = true;
                bestDb = m;
                bestCost = sum;
                bestK = k;
            }
            return;
        }
        if (fronts[d].empty()) return self(self, d + 1, sum);
        for (k[d] = 0; k[d] < fronts[d].size(); ++k[d]) {
            if (sum + cost[d][k[d]] > budgetMs) break; // the front is by cost ascending
            self(self, d + 1, sum + cost[d][k[d]]);
        }
        k[d] = 0;
    };
    visit(visit, 0, 0.0);
    if (!found) { // nothing fits: the cheapest of each
        std::fill(bestK.begin(), bestK.end(), 0);
        c.fits = false;
    }
    c.predictedMs = 0;
    std::vector<double> chosenDb(n, 0.0), w = weights;
    bool converged = true;
    for (std::size_t d = 0; d < n; ++d) {
        if (fronts[d].empty()) {
            w[d] = 0;
            continue;
        }
        c.point[d] = fronts[d][bestK[d]];
        c.predictedMs += cost[d][bestK[d]];
        chosenDb[d] = db[d][bestK[d]];
        if (bestK[d] + 1 != fronts[d].size()) converged = false;
    }
    c.predictedDb = mixPsnr(chosenDb, w);
    c.converged = converged;
    std::ostringstream note;
    char buf[160];
    if (!c.fits) {
        std::snprintf(buf, sizeof buf, "no setting meets %.1f ms: the cheapest needs %.1f ms", budgetMs, c.predictedMs);
        note << buf;
    } else if (c.converged && std::isfinite(budgetMs)) {
        std::snprintf(buf, sizeof buf, "the most accurate setting fits (%.1f of %.1f ms)", c.predictedMs, budgetMs);
        note << buf;
    }
    for (const std::string& m : missing) note << (note.tellp() > 0 ? "; " : "") << "no trade table for " << m;
    c.note = note.str();
    return c;
}

double QualityGovernor::effectiveBudget(const std::vector<ComponentDemand>& demands) const {
    if (!std::isfinite(m_budgetMs)) return m_budgetMs;
    std::vector<int> cheapest(demands.size(), -1);
    for (std::size_t d = 0; d < demands.size(); ++d)
        if (const TradeTable* t = table(demands[d].component)) cheapest[d] = paretoFront(*t, demands[d].pixels).front();
    const double lo = predictedMs(demands, cheapest);
    if (m_budgetMs <= lo) return m_budgetMs;
    return lo + m_speedAccuracy * (m_budgetMs - lo);
}

GovernorChoice QualityGovernor::next(const std::vector<ComponentDemand>& demands) {
    double budget = effectiveBudget(demands);
    const bool refining = m_still >= m_stillDelayS;
    if (refining && std::isfinite(budget)) budget *= std::pow(2.0, std::min(60, ++m_stillFrames));
    GovernorChoice best = chooseFor(demands, budget);
    best.budgetMs = budget;
    std::vector<std::string> comps;
    for (const ComponentDemand& d : demands) comps.push_back(d.component);
    if (!refining && comps == m_currentComponents && m_current.size() == demands.size() && m_current != best.point) {
        // Hysteresis: a step up that would use nearly all of the budget waits while the current
        // setting still fits; a step down (the current no longer fits) is taken at once.
        const double currentMs = predictedMs(demands, m_current);
        // …and a step up to a setting that overran the budget in the last kOverrunMemory frames
        // waits too (what the feedback alone would flip back and forth on).
        const bool overranLately = heldBack(best.point, budget);
        if (currentMs <= budget && best.predictedMs > currentMs && (best.predictedMs > (1.0 - m_hysteresis) * budget || overranLately)) {
            GovernorChoice keep = best;
            keep.point = m_current;
            keep.predictedMs = currentMs;
            std::vector<double> dbs, ws;
            bool converged = true;
            for (std::size_t d = 0; d < demands.size(); ++d) {
                const TradeTable* t = table(demands[d].component);
                if (!t || m_current[d] < 0) continue;
                dbs.push_back(errorAt(*t, t->points[std::size_t(m_current[d])], demands[d].pixels));
                ws.push_back(demands[d].weight);
                if (paretoFront(*t, demands[d].pixels).back() != m_current[d]) converged = false;
            }
            keep.predictedDb = mixPsnr(dbs, ws);
            keep.converged = converged;
            keep.fits = true;
            best = keep;
        }
    }
    m_current = best.point;
    m_currentComponents = comps;
    m_lastBudgetMs = budget;
    ++m_frame;
    return best;
}

void QualityGovernor::observeFrame(const GovernorChoice& ran, double measuredMs) {
    if (!(measuredMs > 0) || !std::isfinite(measuredMs) || !(ran.predictedMs > 0)) return;
    // An overrun counts from a setting's second frame on: its first may hold one-off work (a
    // shader rebuilt for the new knobs, a texture resized). A first frame that overran again
    // within the memory counts too: one-off work is not done twice, and a choice alternating
    // between a cheap setting and a dear one (the feedback's scale pulled up by the dear one's
    // frame, down by the cheap one's) has no second frames at all.
    if (measuredMs > ran.budgetMs) {
        if (ran.point == m_lastObserved) {
            m_overrun[ran.point] = {m_frame, measuredMs};
        } else {
            const auto f = m_firstOverrun.find(ran.point);
            if (f != m_firstOverrun.end() && m_frame - f->second.frame < kOverrunMemory)
                m_overrun[ran.point] = {m_frame, std::min(measuredMs, f->second.ms)}; // both frames took at least this
            m_firstOverrun[ran.point] = {m_frame, measuredMs};
        }
    }
    m_lastObserved = ran.point;
    const double raw = ran.predictedMs / m_scale; // the tables' prediction before the feedback
    double ratio = measuredMs / raw;
    ratio = std::clamp(ratio, m_scale / 4.0, m_scale * 4.0);
    m_scale = std::max(0.05, std::exp((1.0 - m_gain) * std::log(m_scale) + m_gain * std::log(ratio)));
}

void QualityGovernor::interacted() {
    m_still = 0;
    m_stillFrames = 0;
}

void QualityGovernor::stillFor(double seconds) {
    if (seconds < m_still) m_stillFrames = 0;
    m_still = seconds;
}

std::string GovernorChoice::summary(const std::vector<TradeTable>& tables) const {
    std::ostringstream s;
    for (std::size_t d = 0; d < point.size(); ++d) {
        if (d) s << " + ";
        s << component[d] << ": ";
        const TradeTable* t = nullptr;
        for (const TradeTable& x : tables)
            if (x.component == component[d]) t = &x;
        if (!t || point[d] < 0) s << "(no table)";
        else s << t->points[std::size_t(point[d])].label;
    }
    char buf[128];
    std::snprintf(buf, sizeof buf, " | %.1f ms predicted, %.1f dB", predictedMs, predictedDb);
    s << buf;
    if (std::isfinite(budgetMs)) {
        std::snprintf(buf, sizeof buf, " (budget %.1f ms)", budgetMs);
        s << buf;
    } else {
        s << " (best still image)";
    }
    if (!note.empty()) s << "; " << note;
    return s.str();
}

} // namespace trephine::session
