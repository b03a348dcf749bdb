// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The quality governor: chooses the renderers' knobs for a frame budget from measured trade
/// tables (cost and error of each setting, on this machine), instead of a fixed sample distance.
/// VTK's AutoAdjustSampleDistances and Slicer's adaptive quality trade time only and are blind
/// to error; here every candidate setting carries the error it was measured to give (PSNR in dB
/// against the converged reference), and the governor takes the setting of least predicted error
/// whose predicted cost fits the budget: the best point of the Pareto front under the budget.
///
/// Several components drawn in one frame (the skull's ray caster, the brain's tetrahedral ray
/// caster) add their costs, and their errors combine as the pixel-weighted mean squared error of
/// the frame (PSNR of the mix). A feedback term follows the measured frame times (a table
/// measured on another load or size still converges to the budget), and when the view is still
/// the budget grows frame by frame until the image is the converged one (progressive refinement
/// by error, as VTK's still/interactive update rates do by time).
///
/// No Qt, VTK or ITK: the GUI, `trephine render --budget-ms`, `trephine bench governor` and the
/// GPU machine's core benchmarks use the same class.
#include <algorithm>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace trephine::session {

/// One measured setting of one component: its knobs, its cost and its error.
struct TradePoint {
    std::string label;                   ///< e.g. "1.00 mm refined, sub-steps 0.5 vox"
    std::map<std::string, double> knobs; ///< e.g. {"sample_mm": 1, "refine": 1, "substep_vox": 0.5}
    double costMs = 0;                   ///< per frame, at the table's pixel count
    double errorDb = 0;                  ///< PSNR against the converged reference (higher is better)
    /// The error at 4× the table's pixels (twice the width and height), for knobs whose error
    /// depends on the frame's size (a reduced image resolution blurs fewer features at more
    /// pixels); NaN: the same at every size.
    double errorDb4x = std::numeric_limits<double>::quiet_NaN();
};

/// The measured trade of one component in one mode (e.g. "skull.iso", "skull.fvr", "brain").
struct TradeTable {
    std::string component;
    double pixels = 0;  ///< the pixel count the costs were measured at
    /// The part of every cost that does not grow with the pixels (per-frame overhead, ms): a
    /// cost at p pixels is predicted as fixedMs + (costMs − fixedMs)·p / pixels.
    double fixedMs = 0;
    std::string source; ///< "calibrated on <renderer>, <date>" or "shipped defaults"
    std::vector<TradePoint> points;
    /// The error of a setting as good as the reference (dB): an exact match has infinite PSNR,
    /// which would make one component's exactness hide the others in a mix.
    double convergedDb = 60.0;
};

/// A setting's predicted error (dB, capped at the table's convergedDb) at `pixels` (≤ 0: the
/// table's own): errorDb, or where errorDb4x was measured, interpolated in log pixels between the
/// two sizes (extrapolated up to 16× the pixels, then held).
double errorAt(const TradeTable& table, const TradePoint& p, double pixels);
/// The table's Pareto front at `pixels` (≤ 0: the table's own): indices of the points no other
/// point beats in both cost and error (ties: the cheaper; equal cost: the more accurate), by cost
/// ascending (so error ascending too).
std::vector<int> paretoFront(const TradeTable& table, double pixels = 0);
/// The table with settings between its measured ones along a continuous knob (the sample
/// distance): between two measured points that differ only in `knob`, `between` more at
/// geometrically spaced values, their cost interpolated linearly in 1/knob (a ray caster's cost
/// is an overhead plus a part proportional to the samples) and their error (both sizes) linearly
/// in log knob. The new points carry the knob "interpolated" = 1 and a label with their value
/// ("1.37 mm, 1/1.5 resolution (interpolated)"); the measured points stay as they are. So a
/// budget between two measured costs is used, not rounded down to the cheaper setting.
TradeTable interpolated(const TradeTable& table, int between = 3, const std::string& knob = "sample_mm");
/// Checks a table: finite non-negative costs, finite errors, at least one point; throws Error
/// naming the component and the point otherwise.
void validate(const TradeTable& table);

/// One component the frame draws: which table, at how many pixels, and its share of the frame's
/// pixels in the error mix (0: drawn but not counted in the error).
struct ComponentDemand {
    std::string component;
    double pixels = 0;
    double weight = 1.0;
};

/// What the governor chose for one frame.
struct GovernorChoice {
    /// Per demanded component, the chosen point's index in its table (−1: no table for it).
    std::vector<int> point;
    std::vector<std::string> component;
    double predictedMs = 0;     ///< with the feedback scale applied
    double predictedDb = 0;     ///< PSNR of the frame's mix
    double budgetMs = 0;        ///< the budget it was chosen for (infinite: best still image)
    bool fits = true;           ///< false: no setting meets the budget; the cheapest was taken
    bool converged = false;     ///< every component at its most accurate point
    std::string note;           ///< why, for people ("no setting meets 8 ms: the cheapest needs 21 ms")
    /// One line: "skull.iso: 1.00 mm refined … | 412 ms predicted, 35.2 dB".
    std::string summary(const std::vector<TradeTable>& tables) const;
};

/// The budget of "best still image": the converged setting whatever it costs.
inline constexpr double kBestStillImage = std::numeric_limits<double>::infinity();

class QualityGovernor {
  public:
    /// Replaces the tables (validated; throws Error naming a bad one). Each is used with
    /// settings interpolated between its measured ones along the sample distance
    /// (`interpolated(table, interpolation())`), so that tables() holds those too.
    void setTables(std::vector<TradeTable> tables);
    /// Settings added between two measured sample distances (0: the measured ones alone; default
    /// 3). Takes effect at the next setTables.
    void setInterpolation(int between) { m_between = std::max(0, between); }
    int interpolation() const { return m_between; }
    const std::vector<TradeTable>& tables() const { return m_tables; }
    const TradeTable* table(const std::string& component) const;

    /// The frame budget in ms (> 0; kBestStillImage: always the converged setting).
    void setBudgetMs(double ms);
    double budgetMs() const { return m_budgetMs; }
    /// The "Speed ⟷ Accuracy" slider, 0 … 1: the share of the budget above the cheapest setting
    /// that may be spent (0: the cheapest setting; 1, the default: the whole budget).
    void setSpeedAccuracy(double s);
    double speedAccuracy() const { return m_speedAccuracy; }

    /// The best choice for `budgetMs` (no feedback history, no hysteresis): the combination of
    /// least predicted error whose predicted cost fits; the cheapest when none fits. Pure: the
    /// same tables, scale and budget give the same choice.
    GovernorChoice chooseFor(const std::vector<ComponentDemand>& demands, double budgetMs) const;

    /// The choice for the next frame, with the interaction state, the slider and the feedback
    /// scale: while interacting (or until still for stillDelayS) the budget holds; when still,
    /// each frame doubles the budget until the converged setting. Keeps the current setting while
    /// it still fits and the better one would need more than (1 − hysteresis) of the budget or
    /// overran it lately.
    GovernorChoice next(const std::vector<ComponentDemand>& demands);
    /// The frame drawn with `ran` took `measuredMs`: updates the feedback scale (measured over
    /// predicted, smoothed in the log domain; outliers beyond 4× clamped).
    void observeFrame(const GovernorChoice& ran, double measuredMs);
    /// The camera or the tool moved (resets the progressive refinement).
    void interacted();
    /// The view has been still for this long (s) before the coming frame.
    void stillFor(double seconds);

    /// Measured over predicted cost, ≥ 0.05 (1 until a frame is observed).
    double costScale() const { return m_scale; }
    /// Forgets the feedback (scale 1, the overrun memory) and the progressive state.
    void resetFeedback() {
        m_scale = 1.0;
        m_overrun.clear();
        m_firstOverrun.clear();
        m_lastObserved.clear();
        interacted();
    }
    void setFeedbackGain(double g) { m_gain = g; } ///< 0 … 1, default 0.5 per frame
    /// A step up waits while the better setting would use more than (1 − h) of the budget
    /// (default 0.02), or while it overran the budget within the last kOverrunMemory frames (on
    /// its second frame or later: a first frame may hold a shader rebuild; but a setting whose
    /// first frame overran twice within the memory is held back too, else a choice alternating
    /// between two settings would never show its overrun on a second frame).
    void setHysteresis(double h) { m_hysteresis = h; }
    static constexpr long kOverrunMemory = 30;
    /// True while a step up to `point` waits because it overran the budget lately: a frame of it
    /// within the last kOverrunMemory frames took longer than `budgetMs` (default: the budget of
    /// the last choice). An overrun of a smaller budget than today's does not hold it back.
    bool heldBack(const std::vector<int>& point, double budgetMs = -1) const {
        const auto o = m_overrun.find(point);
        if (budgetMs < 0) budgetMs = m_lastBudgetMs;
        return o != m_overrun.end() && m_frame - o->second.frame < kOverrunMemory && o->second.ms > budgetMs;
    }
    void setStillDelayS(double s) { m_stillDelayS = s; } ///< default 0.25 s

  private:
    int m_between = 3;
    double effectiveBudget(const std::vector<ComponentDemand>& demands) const;
    double predictedMs(const std::vector<ComponentDemand>& demands, const std::vector<int>& point) const;

    std::vector<TradeTable> m_tables;
    double m_budgetMs = 1000.0 / 30.0;
    double m_speedAccuracy = 1.0;
    double m_scale = 1.0, m_gain = 0.5, m_hysteresis = 0.02, m_stillDelayS = 0.25;
    double m_still = 0; // seconds still
    int m_stillFrames = 0;
    std::vector<int> m_current; // the last choice's points (for hysteresis)
    struct Overrun {
        long frame = 0;
        double ms = 0; // the frame's measured time
    };
    std::map<std::vector<int>, Overrun> m_overrun;      // choices that overran the budget → when, how long
    std::map<std::vector<int>, Overrun> m_firstOverrun; // first frames (after another choice) that overran
    double m_lastBudgetMs = std::numeric_limits<double>::infinity();
    std::vector<int> m_lastObserved;            // the previous observed frame's choice
    long m_frame = 0;
    std::vector<std::string> m_currentComponents;
};

/// A setting's cost (ms at the table's pixels) at `pixels` (≤ 0: the table's own).
double scaledCost(const TradeTable& table, double costMs, double pixels);
/// PSNR (dB) of a frame mixing components of these PSNRs with these pixel weights.
double mixPsnr(const std::vector<double>& db, const std::vector<double>& weights);

} // namespace trephine::session
