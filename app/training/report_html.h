// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The session report as a self-contained HTML page (no network, no scripts): the score table
/// against the case's reference, a top-down map of the skull around the entry (the planned disc,
/// the cut's outline, where it strays most, the breaches), force and bone removal over time with
/// the session's events, and snapshots of the session. Pictures are SVG (and the snapshots PNG)
/// inlined as data: URIs, which both a browser and the app's Qt report view (QTextBrowser) show.
/// The history page lists a case's sessions with the trend of each metric, and a comparison of
/// two sessions side by side. No Qt, VTK or ITK.
#include <string>
#include <utility>
#include <vector>

#include "app/training/history.h"
#include "app/training/score.h"

namespace trephine::training {

struct Snapshot {
    std::string label; ///< "Start", "Half-way (42.0 s)", "Flap lifted (96.3 s)"
    std::string png;   ///< PNG file bytes
};

struct ReportPage {
    std::string caseName, sessionId, started, trajectoryName;
    const SessionMetrics* metrics = nullptr;
    ScoreCard card;
    std::vector<Snapshot> snapshots;
    std::string snapshotNote; ///< why there are none (no display), when there are none
    std::vector<std::string> notes; ///< e.g. the setup's note, a resumed session
};

std::string reportHtml(const ReportPage& page);
/// The top-down map of the cut (SVG document).
std::string cutMapSvg(const SessionMetrics& m, int sizePx = 440);
/// Force and removal over time, with the events (SVG document).
std::string timelineSvg(const SessionMetrics& m, int widthPx = 860, int heightPx = 280);

/// A case's history: every session (unfinished and unreadable ones with why), scored against the
/// reference when there is one, and the trend of the main metrics.
std::string historyHtml(const std::string& caseName, const std::vector<HistoryEntry>& sessions, const Reference* reference);
/// One metric across the complete sessions (SVG document; the reference as a dashed line).
std::string trendSvg(const std::vector<HistoryEntry>& sessions, const std::string& key, const Reference* reference, int widthPx = 400,
                     int heightPx = 170);
/// Two sessions side by side: every metric, the difference, both maps.
std::string compareHtml(const std::string& caseName, const HistoryEntry& a, const HistoryEntry& b, const Reference* reference);

/// The report's "What to work on": up to `most` metrics that scored under 80, lowest first
/// (at equal scores safety first, then measured values before missing ones), each as (metric
/// with value and reference, advice).
std::vector<std::pair<std::string, std::string>> feedback(const ScoreCard& card, int most = 3);

std::string base64(const std::string& bytes);
std::string htmlEscape(const std::string& s);
/// A metric's value as text with its unit ("–" when it does not apply).
std::string formatValue(const MetricDef& d, const std::optional<double>& v);

} // namespace trephine::training
