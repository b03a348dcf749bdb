// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/training_report.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "app/simulation.h"
#include "app/skull_view.h"
#include "planning/case/patient_case.h"
#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"
#include "viewer/core/offscreen.h"

#include <nlohmann/json.hpp>

namespace trephine::app {
namespace fs = std::filesystem;
using namespace trephine::training;

namespace {

std::string pngBytes(vtkRenderWindow* w) {
    const fs::path tmp = fs::temp_directory_path() / ("trephine_snapshot_" + std::to_string(::getpid()) + ".png");
    viewer::writePng(viewer::capture(w), tmp.string());
    std::string bytes = readTextFile(tmp.string());
    std::error_code ec;
    fs::remove(tmp, ec);
    return bytes;
}

std::string fmt1(const char* f, double v) {
    char b[160];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

} // namespace

TrainingReport buildTrainingReport(const CraniotomySetup& setup, const drill::Trajectory& recording, const std::string& caseName,
                                   const std::string& sessionId, const std::string& started, const std::string& trajectoryName,
                                   const TrainingReportOptions& o) {
    auto say = [&](double f, const std::string& what) {
        if (o.progress) o.progress(f, what);
    };
    TrainingReport out;
    session::SessionOptions so = o.session;
    so.journalPath.clear();
    so.durationS = 0;
    so.log = {};
    if (o.live) so.brain = false; // the brain's numbers are the live session's
    say(0.0, "preparing the replay");
    const auto ses = makeCaseSession(setup, so);
    // Snapshots, drawn by the trainer's scene as the replay passes the start, half-way and the flap.
    std::vector<Snapshot> shots;
    std::string shotNote;
    std::unique_ptr<SkullView> view;
    if (o.snapshots) {
        if (!viewer::haveOffscreenGL()) shotNote = "No snapshots: " + viewer::noOffscreenGLReason() + ".";
        else {
            try {
                view = std::make_unique<SkullView>(ses->drilledCt(), setup, o.snapshotSize, ses->burr(), 1.0, 120.0);
            } catch (const std::exception& e) {
                shotNote = std::string("No snapshots: ") + e.what();
            }
        }
    } else {
        shotNote = "Snapshots were not asked for.";
    }
    auto shoot = [&](const std::string& label, const drill::ToolPose& tool) {
        if (!view) return;
        const drill::VoxelBox box = ses->takeBoneChanges();
        if (!box.empty()) view->scene->updateVoxels(ses->drilledCt(), box.lo, box.hi);
        view->scene->setDrill(ses->burr(), toolMatrix(tool));
        view->render();
        shots.push_back({label, pngBytes(view->window)});
    };
    if (recording.samples.size() >= 2) shoot("Start", recording.samples.front().pose());
    const double half = 0.5 * recording.duration();
    bool halfTaken = false, flapTaken = false;
    drill::ToolPose last = recording.samples.empty() ? drill::ToolPose{} : recording.samples.front().pose();
    out.metrics = computeMetrics(*ses, recording, {}, [&](double f) { say(0.05 + 0.85 * f, "replaying the session"); },
                                 [&](double t, const drill::TickResult& r) {
                                     last = r.proxy;
                                     if (!halfTaken && t >= half) {
                                         halfTaken = true;
                                         shoot(fmt1("Half-way (%.1f s)", t), r.proxy);
                                     }
                                     if (!flapTaken && ses->drill().stats().flapLifted) {
                                         flapTaken = true;
                                         shoot(fmt1("Flap lifted (%.1f s)", t), r.proxy);
                                     }
                                 });
    if (!flapTaken) shoot(fmt1("End, the flap not lifted (%.1f s)", recording.duration()), last);
    view.reset();
    out.metrics.caseName = caseName;
    if (o.live) {
        out.metrics.brainTouched = o.live->brainSimulated && o.live->brainTouches > 0;
        out.metrics.brainPeakForceN = o.live->brainPeakForceN;
        out.metrics.brainMaxDisplacementMm = o.live->brainMaxDisplacementMm;
        out.metrics.brainTouchS = o.live->brainTouchS;
        out.metrics.brainSource = "live";
    }
    say(0.92, "scoring against the case's reference");
    std::vector<std::string> notes;
    if (!setup.note.empty()) notes.push_back(setup.note);
    if (const std::string n = setup.reconstructionNote(); !n.empty()) notes.push_back("the CT's " + n);
    if (!setup.caseDir.empty()) {
        try {
            out.reference = readReference(setup.caseDir);
        } catch (const std::exception& e) {
            out.referenceProblem = std::string("The case's reference cannot be read: ") + e.what();
        }
    }
    if (out.reference && out.reference->metrics.caseFingerprint != out.metrics.caseFingerprint) {
        out.referenceProblem = "The case's reference was recorded on another CT: not scored against it.";
        out.reference.reset();
    } else if (out.reference && out.reference->metrics.burrSet != out.metrics.burrSet) {
        out.referenceProblem = "The case's reference was recorded with another burr catalogue: not scored against it.";
        out.reference.reset();
    }
    if (!out.referenceProblem.empty()) notes.push_back(out.referenceProblem);
    if (out.reference) {
        const double apart = glm::length(out.reference->metrics.map.centre - out.metrics.map.centre);
        if (apart > 5.0)
            notes.push_back(fmt1("The reference cut its disc %.0f mm from this one (another plan): the outline and the bone removed "
                                 "are compared as performances, not as the same cut.",
                                 apart));
    }
    out.card = scoreSession(out.metrics, out.reference ? &out.reference->metrics : nullptr, out.reference ? out.reference->label : "");
    ReportPage page;
    page.caseName = caseName;
    page.sessionId = sessionId;
    page.started = started;
    page.trajectoryName = trajectoryName;
    page.metrics = &out.metrics;
    page.card = out.card;
    page.snapshots = std::move(shots);
    page.snapshotNote = shotNote;
    page.notes = notes;
    out.html = reportHtml(page);
    say(1.0, "done");
    return out;
}

RecordedSession recordSession(const std::string& caseDir, const CraniotomySetup& setup, const drill::Trajectory& recording,
                              const std::string& reportJson, const std::string& started, const std::string& trajectoryName,
                              const TrainingReportOptions& o) {
    RecordedSession r;
    const std::string caseName = PatientCase::open(caseDir).name();
    r.report = buildTrainingReport(setup, recording, caseName, folderNameFor(started), started, trajectoryName, o);
    SessionRecord rec;
    rec.started = started;
    rec.ended = isoNow();
    rec.caseName = caseName;
    rec.trajectoryName = trajectoryName;
    rec.metrics = r.report.metrics;
    rec.reportJson = reportJson;
    rec.html = r.report.html;
    rec.recording = &recording;
    r.folder = writeSessionFolder(caseDir, rec);
    r.htmlPath = (fs::path(r.folder) / "report.html").string();
    return r;
}

std::string writeScriptedReference(const std::string& caseDir, const std::function<void(double, const std::string&)>& progress) {
    const CraniotomySetup s = loadCraniotomySetup(caseDir, "");
    const std::size_t burr = drill::kDefaultBurr;
    std::string summary;
    // Measured as stored: through the CSV (its rounding changes a replay a little), so a replay of
    // reference/recording.csv gives exactly these metrics.
    const drill::Trajectory t = drill::parseTrajectoryCsv(
        drill::trajectoryToCsv(session::flapTrajectory(s, drill::standardBurr(burr), 20.0, s.brainMask.has_value(), &summary)), "reference");
    TrainingReportOptions o;
    o.session.burr = burr;
    o.snapshots = false;
    o.progress = progress;
    const TrainingReport r = buildTrainingReport(s, t, PatientCase::open(caseDir).name(), "reference", isoNow(), "scripted", o);
    const std::string label = "the scripted flap craniotomy (scripted: 5 turns and 3 cleaning rounds with " + drill::standardBurr(burr).name +
                              (s.brainMask ? ", then a 6 mm press on the brain)" : ")");
    writeReference(caseDir, r.metrics, t, label, true);
    return "reference: " + label + ", " + fmt1("%.1f s", r.metrics.durationS) + (r.metrics.flapLifted ? ", flap lifted" : ", the flap NOT lifted") +
           "\n";
}

int runSimReport(const SimReportOptions& o) {
    if (o.out.empty()) throw Error("sim report: give --out FILE.html");
    const std::string caseName = PatientCase::open(o.caseDir).name();
    drill::Trajectory rec;
    std::string id, started, trajectory;
    std::optional<HistoryEntry> entry; ///< the session of the history reported on (none for --recording)
    TrainingReportOptions tro;
    tro.snapshots = o.snapshots;
    tro.session.burr = o.burr;
    if (!o.recording.empty()) {
        drill::RecordingEnd end;
        rec = drill::readRecordingCsv(o.recording, end);
        if (end.truncated) std::printf("sim report: %s was cut short: it ends at %.3f s\n", o.recording.c_str(), end.endsAtS);
        id = fs::path(o.recording).stem().string();
        started = id;
    } else {
        std::optional<HistoryEntry>& e = entry;
        if (!o.session.empty()) e = findSession(o.caseDir, o.session);
        else e = latestSession(o.caseDir);
        if (!e) throw Error(o.caseDir + ": no complete session in its history (give --recording F.csv)");
        if (e->state != HistoryEntry::State::Complete) throw Error("session " + e->id + " is " + e->stateText() + ": " + e->problem);
        // A session of another case (its CT) or recorded with another burr catalogue replays wrong: refused by name.
        if (e->metrics && !e->metrics->burrSet.empty() && e->metrics->burrSet != burrSetFingerprint())
            throw Error("session " + e->id + " was recorded with another burr catalogue (" + e->metrics->burrSet + ", this Trephine's is " +
                        burrSetFingerprint() + "): its burr changes would replay with the wrong burrs");
        drill::RecordingEnd end;
        rec = drill::readRecordingCsv((fs::path(e->folder) / "recording.csv").string(), end);
        if (end.truncated) std::printf("sim report: the session's recording was cut short: it ends at %.3f s\n", end.endsAtS);
        // The session's own brain numbers (its report.json), as at its end: no FEM in the replay.
        const fs::path rj = fs::path(e->folder) / "report.json";
        if (fs::exists(rj)) {
            try {
                const nlohmann::json j = nlohmann::json::parse(readTextFile(rj.string()));
                drill::SessionReport live;
                const nlohmann::json& b = j.at("brain");
                live.brainSimulated = b.at("simulated").get<bool>();
                live.brainTouches = b.at("touches").get<int>();
                live.brainTouchS = b.at("touch_s").get<double>();
                live.brainPeakForceN = b.at("peak_force_n").get<double>();
                live.brainMaxDisplacementMm = b.at("max_displacement_mm").get<double>();
                tro.live = live;
            } catch (const std::exception& x) {
                std::printf("sim report: %s unreadable (%s): the brain's FEM runs in the replay instead\n", rj.string().c_str(), x.what());
            }
        }
        id = e->id;
        started = e->started;
        trajectory = e->trajectoryName;
        for (std::size_t i = 0; i < drill::standardBurrs().size(); ++i)
            if (drill::standardBurrs()[i].name == e->burr) tro.session.burr = i;
    }
    const CraniotomySetup s = loadCraniotomySetup(o.caseDir, o.planPath);
    if (entry && entry->metrics && !entry->metrics->caseFingerprint.empty() && entry->metrics->caseFingerprint != caseFingerprint(s.scanned))
        throw Error("session " + entry->id + " belongs to another CT than " + o.caseDir + "'s (its grid differs): it cannot be replayed here");
    tro.progress = [last = -1](double f, const std::string& what) mutable {
        const int pc = int(f * 100);
        if (pc / 10 != last / 10) std::fprintf(stderr, "sim report: %3d %% %s\n", pc, what.c_str());
        last = pc;
    };
    const TrainingReport r = buildTrainingReport(s, rec, caseName, id, started, trajectory, tro);
    writeTextAtomically(o.out, r.html);
    std::printf("session %s: %s\n", id.c_str(),
                r.card.overall ? fmt1("overall %.0f / 100 against the reference", *r.card.overall).c_str() : "not scored (no reference)");
    for (const MetricScore& m : r.card.rows)
        std::printf("  %-36s %14s  ref %14s  %s\n", m.def.label.c_str(), formatValue(m.def, m.value).c_str(),
                    m.reference ? formatValue(m.def, m.reference).c_str() : "–", m.score ? fmt1("%.0f", *m.score).c_str() : "");
    std::printf("wrote %s\n", o.out.c_str());
    return 0;
}

int runSimHistory(const SimHistoryOptions& o) {
    const std::string caseName = PatientCase::open(o.caseDir).name();
    const std::vector<HistoryEntry> h = listHistory(o.caseDir);
    std::optional<Reference> ref;
    try {
        ref = readReference(o.caseDir);
    } catch (const std::exception& e) {
        std::printf("the reference cannot be read: %s\n", e.what());
    }
    std::printf("%zu session(s) of %s%s\n", h.size(), caseName.c_str(), ref ? (", reference: " + ref->label).c_str() : ", no reference");
    for (const HistoryEntry& e : h) {
        std::string score = "–";
        if (e.metrics && ref)
            if (const auto ov = scoreSession(*e.metrics, &ref->metrics, ref->label).overall) score = fmt1("%.0f", *ov);
        std::printf("  %-24s %-10s %5s  %s\n", e.id.c_str(), e.stateText().c_str(), score.c_str(),
                    e.metrics ? fmt1("%.1f s", e.metrics->durationS).c_str() : e.problem.c_str());
    }
    if (!o.html.empty()) {
        writeTextAtomically(o.html, historyHtml(caseName, h, ref ? &*ref : nullptr));
        std::printf("wrote %s\n", o.html.c_str());
    }
    if (!o.compareA.empty() || !o.compareB.empty()) {
        if (o.compareA.empty() || o.compareB.empty()) throw Error("sim history --compare takes two session ids");
        const HistoryEntry a = findSession(o.caseDir, o.compareA), b = findSession(o.caseDir, o.compareB);
        const std::string out = o.html.empty() ? "compare.html" : (fs::path(o.html).parent_path() / "compare.html").string();
        writeTextAtomically(out, compareHtml(caseName, a, b, ref ? &*ref : nullptr));
        std::printf("wrote %s\n", out.c_str());
    }
    return 0;
}

int runSimReference(const SimReferenceOptions& o) {
    if (o.scripted == !o.session.empty()) throw Error("sim reference: give --session ID or --scripted (one of them)");
    if (o.scripted) {
        std::printf("%s", writeScriptedReference(o.caseDir, [last = -1](double f, const std::string& what) mutable {
                              const int pc = int(f * 100);
                              if (pc / 10 != last / 10) std::fprintf(stderr, "sim reference: %3d %% %s\n", pc, what.c_str());
                              last = pc;
                          }).c_str());
        return 0;
    }
    const HistoryEntry e = findSession(o.caseDir, o.session);
    markReference(o.caseDir, e, o.label.empty() ? "session " + e.id : o.label);
    std::printf("session %s is now the reference of %s\n", e.id.c_str(), o.caseDir.c_str());
    return 0;
}

} // namespace trephine::app
