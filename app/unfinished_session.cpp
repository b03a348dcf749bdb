// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/unfinished_session.h"

#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "app/training/history.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"

namespace trephine::app {
namespace fs = std::filesystem;

std::string UnfinishedSession::describe() const {
    char b[400];
    std::snprintf(b, sizeof b, "'%s', started %s, %.1f s recorded%s", trajectory.name.c_str(), started.c_str(), end.endsAtS,
                  end.truncated ? " (its last line cut short)" : "");
    return problem.empty() ? std::string(b) : std::string(b) + ": " + problem;
}

std::string unfinishedSessionFolder(const std::string& caseFolder) { return (fs::path(caseFolder) / "session_unfinished").string(); }

std::string beginSessionRecord(const std::string& caseFolder, const plan::Trajectory& t, std::size_t burr) {
    const fs::path dir = unfinishedSessionFolder(caseFolder);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw Error(dir.string() + ": cannot make the session's folder (" + ec.message() + ")");
    plan::Plan p;
    p.trajectories.push_back(t);
    p.selected = 0;
    plan::savePlan(p, (dir / "plan.json").string());
    nlohmann::json j;
    j["format"] = "trephine-unfinished-session";
    j["started"] = training::isoNow();
    j["burr"] = burr;
    j["recording"] = "recording.csv";
    writeTextAtomically((dir / "session.json").string(), j.dump(2) + "\n");
    return (dir / "recording.csv").string();
}

std::optional<UnfinishedSession> findUnfinishedSession(const std::string& caseFolder) {
    const fs::path dir = unfinishedSessionFolder(caseFolder);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return std::nullopt;
    UnfinishedSession u;
    u.folder = dir.string();
    u.recordingPath = (dir / "recording.csv").string();
    try {
        const nlohmann::json j = nlohmann::json::parse(readTextFile((dir / "session.json").string()));
        u.started = j.value("started", std::string());
        u.burr = j.value("burr", std::size_t(0));
        const plan::Plan p = plan::loadPlan((dir / "plan.json").string());
        if (!p.current() || !p.current()->complete()) throw Error((dir / "plan.json").string() + ": no complete trajectory");
        u.trajectory = *p.current();
        u.recording = drill::readRecordingCsv(u.recordingPath, u.end);
    } catch (const std::exception& e) {
        u.problem = e.what();
    }
    return u;
}

void endSessionRecord(const std::string& caseFolder) {
    std::error_code ec;
    fs::remove_all(unfinishedSessionFolder(caseFolder), ec);
}

std::string setAsideUnfinishedSession(const std::string& caseFolder) {
    const auto u = findUnfinishedSession(caseFolder);
    if (!u) return {};
    std::string stamp = u->started.empty() ? training::isoNow() : u->started;
    for (char& c : stamp)
        if (c == ':') c = '-';
    const fs::path kept = fs::path(caseFolder) / ("session_" + stamp + "_unfinished_trajectory.csv");
    std::error_code ec;
    if (fs::exists(u->recordingPath, ec)) {
        fs::rename(u->recordingPath, kept, ec);
        if (ec) throw Error(kept.string() + ": cannot keep the unfinished session's recording (" + ec.message() + ")");
    }
    endSessionRecord(caseFolder);
    return kept.string();
}

} // namespace trephine::app
