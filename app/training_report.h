// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Training reports on a case, the desktop side of app/training/: a session's recording replayed
/// to its metrics and score (against the case's reference) and its page rendered with three
/// snapshots of the session (start, half-way, the flap) drawn by the trainer's scene; the
/// session kept in the case's history; the scripted reference of a case; and the CLI verbs
/// `sim report`, `sim history`, `sim reference`.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>

#include "app/session/craniotomy_setup.h"
#include "app/session/simulation_session.h"
#include "app/training/history.h"
#include "app/training/report_html.h"

namespace trephine::app {

using session::CraniotomySetup;

struct TrainingReportOptions {
    session::SessionOptions session; ///< as the session ran (burr, FEM region); journal and duration are ignored
    /// A live session's own report: the replay then runs without the brain's FEM (the costly part:
    /// a replay's FEM runs every step inside the ticks) and the brain touch's numbers are the live
    /// session's. nullopt: the replay runs the FEM (recordings, the reference).
    std::optional<drill::SessionReport> live;
    bool snapshots = true;           ///< needs an X display; without one the page says so
    int snapshotSize = 480;
    /// Progress for people (fraction 0..1 and what is being done); optional.
    std::function<void(double, const std::string&)> progress;
};

struct TrainingReport {
    training::SessionMetrics metrics;
    training::ScoreCard card;
    std::string html;
    std::optional<training::Reference> reference;
    std::string referenceProblem; ///< why the case's reference could not be read ("" when fine or none)
};

/// Replays `recording` on `setup` (a fresh session with the case's brain), measures it, scores it
/// against the case's reference and renders the page. Throws Error for a recording that is not
/// this case's.
TrainingReport buildTrainingReport(const CraniotomySetup& setup, const drill::Trajectory& recording, const std::string& caseName,
                                   const std::string& sessionId, const std::string& started, const std::string& trajectoryName,
                                   const TrainingReportOptions& o);

/// A finished session into the case's history: its report built and everything written to a new
/// session folder; returns the folder (report.html in it).
struct RecordedSession {
    std::string folder, htmlPath;
    TrainingReport report;
};
RecordedSession recordSession(const std::string& caseDir, const CraniotomySetup& setup, const drill::Trajectory& recording,
                              const std::string& reportJson, const std::string& started, const std::string& trajectoryName,
                              const TrainingReportOptions& o);

/// The case's scripted reference: the demonstration flap craniotomy with a press on the brain
/// (sim demo-trajectory --flap --touch) measured and stored as <case>/reference, labelled
/// "scripted". Returns a line for people.
std::string writeScriptedReference(const std::string& caseDir, const std::function<void(double, const std::string&)>& progress = {});

struct SimReportOptions {
    std::string caseDir, session, recording, out, planPath;
    std::size_t burr = 3;
    bool snapshots = true;
};
/// `trephine sim report`: a session of the history (default: the newest) or a recording, as a page.
int runSimReport(const SimReportOptions& o);
struct SimHistoryOptions {
    std::string caseDir, html, compareA, compareB;
};
/// `trephine sim history`: the case's sessions with their scores (and the page, a comparison).
int runSimHistory(const SimHistoryOptions& o);
struct SimReferenceOptions {
    std::string caseDir, session, label;
    bool scripted = false;
};
/// `trephine sim reference`: mark a session as the case's reference, or make the scripted one.
int runSimReference(const SimReferenceOptions& o);

} // namespace trephine::app
