// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// A trainee's history on a case: every session is kept in its own timestamped folder,
///   <case>/sessions/<YYYYMMDDTHHMMSSZ>/
///     session.json   what it was (format, when, the case's fingerprint, the burr set, the burr)
///     recording.csv  the device, 1 kHz (replays recompute everything from it)
///     metrics.json   the metrics (training/metrics.h)
///     report.json    the session report, report.html the page with pictures
/// and the case's reference performance in <case>/reference/ (the same files and reference.json:
/// its label, whether it was scripted, which session it came from). A session that did not end
/// (<case>/session_unfinished/, or a recording set aside as session_*_unfinished_trajectory.csv)
/// is listed as unfinished, not lost; a folder that cannot be read is listed with the reason and
/// the rest of the history still shows. No Qt, VTK or ITK.
#include <optional>
#include <string>
#include <vector>

#include "app/training/metrics.h"

namespace trephine::training {

inline constexpr int kSessionFolderFormat = 1;

struct HistoryEntry {
    enum class State { Complete, Unfinished, Unreadable };
    State state = State::Complete;
    std::string id;        ///< the folder's name (its start time), or the unfinished file's
    std::string folder;    ///< the session folder (or the unfinished recording's path)
    std::string started;   ///< ISO 8601 UTC
    std::string burr, trajectoryName;
    std::string problem;   ///< why it cannot be read / scored ("" when fine)
    std::optional<SessionMetrics> metrics;
    std::string stateText() const; ///< "complete", "unfinished", "unreadable"
};

struct Reference {
    SessionMetrics metrics;
    std::string label;     ///< e.g. "scripted flap craniotomy (scripted)"
    bool scripted = false;
    std::string source;    ///< the session id it came from ("" for scripted)
};

std::string sessionsFolder(const std::string& caseDir);
std::string referenceFolder(const std::string& caseDir);

/// What a finished session leaves.
struct SessionRecord {
    std::string started, ended; ///< ISO 8601 UTC (started: also the folder's name, made unique)
    std::string caseName, trajectoryName;
    SessionMetrics metrics;
    std::string reportJson, html;
    const drill::Trajectory* recording = nullptr;
};
/// Writes a session's folder (each file atomically; the folder appears under its final name only
/// once whole); returns its path.
std::string writeSessionFolder(const std::string& caseDir, const SessionRecord& r);
/// Rewrites a session folder's report.html (a report rendered again).
void writeSessionHtml(const std::string& folder, const std::string& html);

/// Every session of the case, oldest first; never throws for one bad folder (its entry says why).
std::vector<HistoryEntry> listHistory(const std::string& caseDir);
/// One session by id (its folder's name); throws Error naming the case and the id when absent.
HistoryEntry findSession(const std::string& caseDir, const std::string& id);
/// The newest complete session, or nullopt.
std::optional<HistoryEntry> latestSession(const std::string& caseDir);

/// The case's reference (nullopt: none; throws Error naming the file when it is there but unreadable).
std::optional<Reference> readReference(const std::string& caseDir);
/// Marks a complete session (its folder) as the case's reference, replacing any other.
void markReference(const std::string& caseDir, const HistoryEntry& session, const std::string& label);
/// A reference not from a session folder (the scripted craniotomy when a case is built).
void writeReference(const std::string& caseDir, const SessionMetrics& m, const drill::Trajectory& recording, const std::string& label,
                    bool scripted);

/// Now, as ISO 8601 UTC ("2026-12-18T15:20:00Z"), and as a folder name ("20261218T152000Z").
std::string isoNow();
std::string folderNameFor(const std::string& iso);

} // namespace trephine::training
