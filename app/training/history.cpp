// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/training/history.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <functional>

#include <nlohmann/json.hpp>

#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"

namespace trephine::training {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

void copyAtomically(const fs::path& from, const fs::path& to) {
    writeAtomically(to.string(), [&](const std::string& tmp) {
        std::error_code ec;
        fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
        if (ec) throw Error(from.string() + ": cannot copy to " + to.string() + " (" + ec.message() + ")");
    });
}

/// Reads a session folder's session.json and metrics.json into `e` (problem set on failure).
void readFolder(const fs::path& dir, HistoryEntry& e) {
    try {
        const fs::path sj = dir / "session.json";
        if (!fs::exists(sj)) throw Error(sj.string() + ": missing (not a session folder, or one cut short while it was written)");
        json j;
        try {
            j = json::parse(readTextFile(sj.string()));
        } catch (const json::exception& x) {
            throw Error(sj.string() + ": not valid JSON (" + x.what() + ")");
        }
        if (j.value("format", std::string()) != "trephine-session") throw Error(sj.string() + ": not a Trephine session (format)");
        e.started = j.value("started", std::string());
        const double version = j.contains("version") && j.at("version").is_number() ? j.at("version").get<double>() : 0.0;
        if (version > kSessionFolderFormat)
            throw Error(sj.string() + ": written by a newer Trephine (session version " + j.at("version").dump() + "; this one reads up to " +
                        std::to_string(kSessionFolderFormat) + ")");
        e.started = j.value("started", std::string());
        e.burr = j.value("burr", std::string());
        e.trajectoryName = j.value("trajectory", std::string());
        const fs::path mj = dir / "metrics.json";
        e.metrics = metricsFromJson(readTextFile(mj.string()), mj.string());
        e.state = HistoryEntry::State::Complete;
    } catch (const std::exception& x) {
        e.state = HistoryEntry::State::Unreadable;
        e.problem = x.what();
        e.metrics.reset();
    }
}

} // namespace

std::string HistoryEntry::stateText() const {
    switch (state) {
    case State::Complete: return "complete";
    case State::Unfinished: return "unfinished";
    case State::Unreadable: return "unreadable";
    }
    return "?";
}

std::string sessionsFolder(const std::string& caseDir) { return (fs::path(caseDir) / "sessions").string(); }
std::string referenceFolder(const std::string& caseDir) { return (fs::path(caseDir) / "reference").string(); }

std::string isoNow() {
    const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    std::tm tm{};
    gmtime_r(&t, &tm);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return b;
}

std::string folderNameFor(const std::string& iso) {
    std::string s;
    for (char c : iso)
        if (c != '-' && c != ':') s += c;
    return s.empty() ? "session" : s;
}

std::string writeSessionFolder(const std::string& caseDir, const SessionRecord& r) {
    const fs::path root = sessionsFolder(caseDir);
    std::error_code ec;
    fs::create_directories(root, ec);
    if (ec) throw Error(root.string() + ": cannot make the sessions folder (" + ec.message() + ")");
    // Unique: two sessions ending in the same second get -2, -3…
    const std::string base = folderNameFor(r.started);
    std::string name = base;
    for (int k = 2; fs::exists(root / name) || fs::exists(root / ("." + name + ".new")); ++k) name = base + "-" + std::to_string(k);
    const fs::path tmp = root / ("." + name + ".new"), dir = root / name;
    fs::create_directories(tmp, ec);
    if (ec) throw Error(tmp.string() + ": cannot make the session's folder (" + ec.message() + ")");
    try {
        json j;
        j["format"] = "trephine-session";
        j["version"] = kSessionFolderFormat;
        j["id"] = name;
        j["started"] = r.started;
        j["ended"] = r.ended;
        j["case"] = {{"name", r.caseName}, {"fingerprint", r.metrics.caseFingerprint}};
        j["burr_set"] = r.metrics.burrSet;
        j["burr"] = r.metrics.burr;
        j["trajectory"] = r.trajectoryName;
        writeTextAtomically((tmp / "session.json").string(), j.dump(2) + "\n");
        writeTextAtomically((tmp / "metrics.json").string(), metricsToJson(r.metrics) + "\n");
        if (!r.reportJson.empty()) writeTextAtomically((tmp / "report.json").string(), r.reportJson);
        if (!r.html.empty()) writeTextAtomically((tmp / "report.html").string(), r.html);
        if (r.recording) drill::writeTrajectoryCsv(*r.recording, (tmp / "recording.csv").string());
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }
    fs::rename(tmp, dir, ec);
    if (ec) throw Error(dir.string() + ": cannot put the session's folder in place (" + ec.message() + ")");
    return dir.string();
}

void writeSessionHtml(const std::string& folder, const std::string& html) {
    writeTextAtomically((fs::path(folder) / "report.html").string(), html);
}

std::vector<HistoryEntry> listHistory(const std::string& caseDir) {
    std::vector<HistoryEntry> out;
    std::error_code ec;
    const fs::path root = sessionsFolder(caseDir);
    if (fs::is_directory(root, ec)) {
        for (const fs::directory_entry& d : fs::directory_iterator(root, ec)) {
            const std::string name = d.path().filename().string();
            if (!d.is_directory(ec) || name.empty() || name[0] == '.') continue; // .NAME.new: being written
            HistoryEntry e;
            e.id = name;
            e.folder = d.path().string();
            readFolder(d.path(), e);
            out.push_back(std::move(e));
        }
    }
    // Sessions that did not end: kept, and said so.
    const fs::path unfinished = fs::path(caseDir) / "session_unfinished";
    if (fs::is_directory(unfinished, ec)) {
        HistoryEntry e;
        e.state = HistoryEntry::State::Unfinished;
        e.id = "session_unfinished";
        e.folder = unfinished.string();
        e.problem = "did not end (the app was closed or killed): opening the case offers to resume it";
        try {
            const json j = json::parse(readTextFile((unfinished / "session.json").string()));
            e.started = j.value("started", std::string());
        } catch (const std::exception& x) {
            e.problem += std::string("; its session.json: ") + x.what();
        }
        out.push_back(std::move(e));
    }
    for (const fs::directory_entry& d : fs::directory_iterator(caseDir, ec)) {
        const std::string name = d.path().filename().string();
        const std::string suffix = "_unfinished_trajectory.csv";
        if (name.rfind("session_", 0) == 0 && name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
            HistoryEntry e;
            e.state = HistoryEntry::State::Unfinished;
            e.id = name;
            e.folder = d.path().string();
            e.started = name.substr(8, name.size() - 8 - suffix.size());
            e.problem = "did not end and was set aside: its recording is kept (trephine sim replay reads it)";
            out.push_back(std::move(e));
        }
    }
    // By when they started (ISO times and folder names compared in one form: 20261218T150000Z).
    std::sort(out.begin(), out.end(), [](const HistoryEntry& a, const HistoryEntry& b) {
        const std::string ka = folderNameFor(a.started.empty() ? a.id : a.started), kb = folderNameFor(b.started.empty() ? b.id : b.started);
        return ka != kb ? ka < kb : a.id < b.id;
    });
    return out;
}

HistoryEntry findSession(const std::string& caseDir, const std::string& id) {
    for (HistoryEntry& e : listHistory(caseDir))
        if (e.id == id) return e;
    throw Error(caseDir + ": no session '" + id + "' in its history (trephine sim history --case lists them)");
}

std::optional<HistoryEntry> latestSession(const std::string& caseDir) {
    std::optional<HistoryEntry> last;
    for (HistoryEntry& e : listHistory(caseDir))
        if (e.state == HistoryEntry::State::Complete) last = std::move(e);
    return last;
}

std::optional<Reference> readReference(const std::string& caseDir) {
    const fs::path dir = referenceFolder(caseDir);
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return std::nullopt;
    Reference r;
    const fs::path rj = dir / "reference.json";
    json j;
    try {
        j = json::parse(readTextFile(rj.string()));
    } catch (const json::exception& x) {
        throw Error(rj.string() + ": not valid JSON (" + x.what() + ")");
    }
    try {
        r.label = j.value("label", std::string("reference"));
        r.scripted = j.value("scripted", false);
        r.source = j.value("source", std::string());
    } catch (const json::exception& x) {
        throw Error(rj.string() + ": a field is of the wrong kind (" + x.what() + ")");
    }
    r.metrics = metricsFromJson(readTextFile((dir / "metrics.json").string()), (dir / "metrics.json").string());
    return r;
}

namespace {
void writeReferenceFiles(const std::string& caseDir, const std::function<void(const fs::path&)>& fill, const json& label) {
    const fs::path dir = referenceFolder(caseDir), tmp = fs::path(caseDir) / ".reference.new", old = fs::path(caseDir) / ".reference.old";
    std::error_code ec;
    fs::remove_all(tmp, ec);
    fs::create_directories(tmp, ec);
    if (ec) throw Error(tmp.string() + ": cannot make the reference's folder (" + ec.message() + ")");
    try {
        fill(tmp);
        writeTextAtomically((tmp / "reference.json").string(), label.dump(2) + "\n");
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }
    // Swap in: the old reference is kept until the new one is in place.
    fs::remove_all(old, ec);
    if (fs::exists(dir)) fs::rename(dir, old, ec);
    fs::rename(tmp, dir, ec);
    if (ec) throw Error(dir.string() + ": cannot put the reference in place (" + ec.message() + ")");
    fs::remove_all(old, ec);
}
} // namespace

void markReference(const std::string& caseDir, const HistoryEntry& s, const std::string& label) {
    if (s.state != HistoryEntry::State::Complete || !s.metrics)
        throw Error("session '" + s.id + "' cannot be the reference: it is " + s.stateText() + (s.problem.empty() ? "" : " (" + s.problem + ")"));
    json j = {{"format", "trephine-reference"}, {"label", label}, {"scripted", false}, {"source", s.id}};
    writeReferenceFiles(caseDir, [&](const fs::path& tmp) {
        for (const char* f : {"metrics.json", "recording.csv", "session.json"})
            if (fs::exists(fs::path(s.folder) / f)) copyAtomically(fs::path(s.folder) / f, tmp / f);
    }, j);
}

void writeReference(const std::string& caseDir, const SessionMetrics& m, const drill::Trajectory& recording, const std::string& label,
                    bool scripted) {
    json j = {{"format", "trephine-reference"}, {"label", label}, {"scripted", scripted}, {"source", ""}};
    writeReferenceFiles(caseDir, [&](const fs::path& tmp) {
        writeTextAtomically((tmp / "metrics.json").string(), metricsToJson(m) + "\n");
        drill::writeTrajectoryCsv(recording, (tmp / "recording.csv").string());
    }, j);
}

} // namespace trephine::training
