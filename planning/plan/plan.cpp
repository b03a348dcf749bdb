// SPDX-License-Identifier: GPL-2.0-or-later
#include "planning/plan/plan.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "simulation/common/atomic_file.h"

namespace trephine::plan {
namespace {

using json = nlohmann::json;

constexpr const char* kSchema = "trephine-plan";
constexpr const char* kMarkupsSchema =
    "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#";

std::string fmt3(const glm::dvec3& p) {
    char b[96];
    std::snprintf(b, sizeof b, "(%.2f, %.2f, %.2f)", p.x, p.y, p.z);
    return b;
}

json point(const glm::dvec3& p) { return json::array({p.x, p.y, p.z}); }

glm::dvec3 readPoint(const json& j, const std::string& what) {
    if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
        throw Error(what + ": a point must be an array of three numbers");
    const glm::dvec3 p(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) throw Error(what + ": a point is not finite");
    return p;
}

double angleToPlaneDeg(const glm::dvec3& d, const glm::dvec3& normal) {
    const double s = std::abs(glm::dot(glm::normalize(d), normal));
    return glm::degrees(std::asin(std::min(1.0, s)));
}

} // namespace

double Trajectory::lengthMm() const { return complete() ? glm::length(*target - *entry) : 0.0; }
glm::dvec3 Trajectory::direction() const { return glm::normalize(*target - *entry); }
double Trajectory::angleToAxialDeg() const {
    return complete() && lengthMm() > 0 ? angleToPlaneDeg(*target - *entry, {0, 0, 1}) : 0.0;
}
double Trajectory::angleToMidSagittalDeg() const {
    return complete() && lengthMm() > 0 ? angleToPlaneDeg(*target - *entry, {1, 0, 0}) : 0.0;
}

std::string Plan::freshName() const {
    std::set<std::string> used;
    for (const Trajectory& t : trajectories) used.insert(t.name);
    for (int i = 1;; ++i) {
        const std::string n = "Trajectory " + std::to_string(i);
        if (!used.count(n)) return n;
    }
}

bool Bounds::contains(const glm::dvec3& p) const {
    return p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x <= hi.x && p.y <= hi.y && p.z <= hi.z;
}

void validate(const Plan& p, const Bounds& b, const std::string& what) {
    std::set<std::string> names;
    if (p.selected < -1 || p.selected >= int(p.trajectories.size()))
        throw Error(what + ": selected trajectory " + std::to_string(p.selected) + " does not exist");
    for (const Trajectory& t : p.trajectories) {
        if (t.name.empty()) throw Error(what + ": a trajectory has no name");
        if (!names.insert(t.name).second) throw Error(what + ": two trajectories are named '" + t.name + "'");
        if (!(t.craniotomyRadiusMm > 0.0 && t.craniotomyRadiusMm <= 60.0))
            throw Error(what + ": trajectory '" + t.name + "': craniotomy radius " + std::to_string(t.craniotomyRadiusMm) +
                        " mm is outside (0, 60]");
        for (const auto& [label, pt] : {std::pair{"entry", t.entry}, std::pair{"target", t.target}})
            if (pt && !b.contains(*pt))
                throw Error(what + ": trajectory '" + t.name + "': the " + label + " point " + fmt3(*pt) +
                            " mm lies outside the image (" + fmt3(b.lo) + " to " + fmt3(b.hi) + ")");
    }
}

std::string toJson(const Plan& p) {
    json j;
    j["schema"] = kSchema;
    j["version"] = p.version;
    j["coordinateSystem"] = "LPS";
    j["units"] = "mm";
    j["case"] = p.caseName;
    j["selected"] = p.selected;
    j["trajectories"] = json::array();
    for (const Trajectory& t : p.trajectories) {
        json jt;
        jt["name"] = t.name;
        jt["entry"] = t.entry ? point(*t.entry) : json(nullptr);
        jt["target"] = t.target ? point(*t.target) : json(nullptr);
        jt["craniotomyRadiusMm"] = t.craniotomyRadiusMm;
        j["trajectories"].push_back(jt);
    }
    return j.dump(2) + "\n";
}

Plan fromJson(const std::string& text, const std::string& what) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        throw Error(what + ": not valid JSON (" + std::string(e.what()) + ")");
    }
    Plan p;
    try { // every field read below may meet the wrong JSON type (found by fuzz_plan_json)
        if (!j.is_object() || j.value("schema", "") != kSchema) throw Error(what + ": not a Trephine plan (schema is not '" + kSchema + "')");
        if (!j.contains("version") || !j["version"].is_number_integer()) throw Error(what + ": the plan has no version");
        const int v = j["version"].get<int>();
        if (v != kPlanVersion)
            throw Error(what + ": plan version " + std::to_string(v) + " is not supported (this Trephine reads version " +
                        std::to_string(kPlanVersion) + ")");
        if (j.value("coordinateSystem", "LPS") != "LPS") throw Error(what + ": the plan's coordinate system must be LPS");
        p.caseName = j.value("case", "");
        p.selected = j.value("selected", -1);
        if (!j.contains("trajectories") || !j["trajectories"].is_array()) throw Error(what + ": the plan has no 'trajectories' array");
        for (const json& jt : j["trajectories"]) {
            Trajectory t;
            t.name = jt.at("name").get<std::string>();
            if (!jt.at("entry").is_null()) t.entry = readPoint(jt["entry"], what + ": '" + t.name + "' entry");
            if (!jt.at("target").is_null()) t.target = readPoint(jt["target"], what + ": '" + t.name + "' target");
            t.craniotomyRadiusMm = jt.value("craniotomyRadiusMm", 15.0);
            p.trajectories.push_back(t);
        }
    } catch (const json::exception& e) {
        throw Error(what + ": malformed plan (" + std::string(e.what()) + ")");
    }
    validate(p, Bounds{}, what);
    return p;
}

void savePlan(const Plan& p, const std::string& path) {
    validate(p, Bounds{}, path);
    writeTextAtomically(path, toJson(p));
}

Plan loadPlan(const std::string& path, const Bounds& bounds) {
    Plan p = fromJson(readTextFile(path), path);
    validate(p, bounds, path);
    return p;
}

std::string toMarkupsJson(const Plan& p) {
    json j;
    j["@schema"] = kMarkupsSchema;
    j["markups"] = json::array();
    for (const Trajectory& t : p.trajectories) {
        if (!t.complete()) continue;
        json m;
        m["type"] = "Line";
        m["name"] = t.name;
        m["coordinateSystem"] = "LPS";
        m["coordinateUnits"] = "mm";
        m["locked"] = false;
        m["labelFormat"] = "%N-%d";
        json cps = json::array();
        int id = 1;
        for (const auto& [label, pt] : {std::pair{"entry", *t.entry}, std::pair{"target", *t.target}}) {
            json c;
            c["id"] = std::to_string(id++);
            c["label"] = label;
            c["description"] = "";
            c["associatedNodeID"] = "";
            c["position"] = point(pt);
            c["orientation"] = json::array({-1.0, -0.0, -0.0, -0.0, -1.0, -0.0, 0.0, 0.0, 1.0});
            c["selected"] = true;
            c["locked"] = false;
            c["visibility"] = true;
            c["positionStatus"] = "defined";
            cps.push_back(c);
        }
        m["controlPoints"] = cps;
        m["measurements"] = json::array({json{{"name", "length"}, {"enabled", true}, {"value", t.lengthMm()}, {"units", "mm"},
                                              {"printFormat", "%-#4.4g%s"}}});
        m["display"] = json{{"visibility", true}, {"opacity", 1.0}, {"color", {0.4, 1.0, 1.0}}, {"selectedColor", {1.0, 0.5, 0.5}},
                            {"propertiesLabelVisibility", true}, {"pointLabelsVisibility", true}, {"glyphScale", 3.0}};
        m["trephine"] = json{{"craniotomyRadiusMm", t.craniotomyRadiusMm}};
        j["markups"].push_back(m);
    }
    return j.dump(2) + "\n";
}

Plan fromMarkupsJson(const std::string& text, const std::string& what) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::exception& e) {
        throw Error(what + ": not valid JSON (" + std::string(e.what()) + ")");
    }
    if (!j.is_object() || !j.contains("markups") || !j["markups"].is_array())
        throw Error(what + ": not a 3D Slicer markups file (no 'markups' array)");
    Plan p;
    try {
        for (const json& m : j["markups"]) {
            const std::string type = m.value("type", "");
            const std::string name = m.value("name", p.freshName());
            if (type != "Line" && type != "Fiducial")
                throw Error(what + ": markup '" + name + "' is a " + type + "; a trajectory is a Line (or a two-point point list)");
            const std::string cs = m.value("coordinateSystem", "LPS");
            if (cs != "LPS")
                throw Error(what + ": markup '" + name + "' is in " + cs +
                            " coordinates; save it from 3D Slicer with coordinate system LPS (Trephine's frame)");
            std::optional<glm::dvec3> entry, target;
            std::vector<glm::dvec3> unlabelled;
            for (const json& c : m.at("controlPoints")) {
                if (c.value("positionStatus", "defined") != "defined") continue;
                const glm::dvec3 pt = readPoint(c.at("position"), what + ": markup '" + name + "'");
                const std::string label = c.value("label", "");
                if (label == "entry") entry = pt;
                else if (label == "target") target = pt;
                else unlabelled.push_back(pt);
            }
            // Unlabelled points: the first is the entry, the second the target (Slicer's order
            // when a line is drawn from the skull inwards).
            for (const glm::dvec3& u : unlabelled) {
                if (!entry) entry = u;
                else if (!target) target = u;
            }
            if (!entry || !target)
                throw Error(what + ": markup '" + name + "' lacks " + std::string(!entry ? "an entry" : "a target") +
                            " control point (a trajectory needs both)");
            Trajectory t;
            t.name = name;
            t.entry = entry;
            t.target = target;
            if (m.contains("trephine")) t.craniotomyRadiusMm = m["trephine"].value("craniotomyRadiusMm", 15.0);
            p.trajectories.push_back(t);
        }
    } catch (const json::exception& e) {
        throw Error(what + ": malformed markups (" + std::string(e.what()) + ")");
    }
    if (p.trajectories.empty()) throw Error(what + ": the markups file holds no trajectory");
    p.selected = 0;
    validate(p, Bounds{}, what);
    return p;
}

void exportMarkups(const Plan& p, const std::string& path) {
    bool any = false;
    for (const Trajectory& t : p.trajectories) any = any || t.complete();
    if (!any) throw Error(path + ": the plan has no complete trajectory (entry and target) to export");
    writeTextAtomically(path, toMarkupsJson(p));
}

Plan importMarkups(const std::string& path, const Bounds& bounds) {
    Plan p = fromMarkupsJson(readTextFile(path), path);
    validate(p, bounds, path);
    return p;
}

std::string describe(const Plan& p) {
    std::ostringstream s;
    s << "plan of case '" << p.caseName << "': " << p.trajectories.size() << " trajectories (LPS mm)\n";
    for (std::size_t i = 0; i < p.trajectories.size(); ++i) {
        const Trajectory& t = p.trajectories[i];
        s << (int(i) == p.selected ? "* " : "  ") << t.name << ": entry " << (t.entry ? fmt3(*t.entry) : "—") << ", target "
          << (t.target ? fmt3(*t.target) : "—");
        if (t.complete()) {
            char b[160];
            std::snprintf(b, sizeof b, ", length %.1f mm, %.1f° to the axial plane, %.1f° to the mid-sagittal plane", t.lengthMm(),
                          t.angleToAxialDeg(), t.angleToMidSagittalDeg());
            s << b;
        }
        char r[64];
        std::snprintf(r, sizeof r, ", craniotomy radius %.1f mm\n", t.craniotomyRadiusMm);
        s << r;
    }
    return s.str();
}

void PlanDocument::setAutosavePath(const std::string& path) {
    m_autosave = path;
    if (path.empty()) setSaver({});
    else setSaver([path](const Plan& p) { savePlan(p, path); });
}

} // namespace trephine::plan
