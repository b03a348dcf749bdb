// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The surgical plan: named trajectories (entry and target points) each with a craniotomy disc,
/// as plain data (3D Slicer's practice: state in plain objects, logic Qt-free), its files
/// (versioned JSON in the case folder; 3D Slicer markups `.mrk.json`), and an edit history for
/// undo/redo.
///
/// Frame: every point is in the case's patient frame, LPS millimetres (the CT's frame).
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/common/document.h"
#include "simulation/common/error.h"

namespace trephine::plan {

inline constexpr int kPlanVersion = 1;

struct Trajectory {
    std::string name = "Trajectory 1";
    std::optional<glm::dvec3> entry, target; ///< LPS mm
    double craniotomyRadiusMm = 15.0;        ///< disc on the skull around the entry

    bool complete() const { return entry && target; }
    /// Entry→target distance (mm); 0 until both points exist.
    double lengthMm() const;
    /// Angle (degrees, 0–90) between the trajectory and the axial plane (LPS z = const).
    double angleToAxialDeg() const;
    /// Angle (degrees, 0–90) between the trajectory and the mid-sagittal plane (x = const).
    double angleToMidSagittalDeg() const;
    /// Unit direction entry → target (precondition: complete() and length > 0).
    glm::dvec3 direction() const;
    bool operator==(const Trajectory&) const = default;
};

struct Plan {
    int version = kPlanVersion;
    std::string caseName;
    std::vector<Trajectory> trajectories;
    int selected = -1; ///< index into trajectories, −1 when none
    bool operator==(const Plan&) const = default;

    Trajectory* current() { return selected >= 0 && selected < int(trajectories.size()) ? &trajectories[std::size_t(selected)] : nullptr; }
    const Trajectory* current() const {
        return selected >= 0 && selected < int(trajectories.size()) ? &trajectories[std::size_t(selected)] : nullptr;
    }
    /// A name not used by any trajectory ("Trajectory N").
    std::string freshName() const;
};

/// Patient-frame bounds a plan's points must lie in (the CT's voxel-centre box, with a margin).
struct Bounds {
    glm::dvec3 lo{-1e9}, hi{1e9};
    bool contains(const glm::dvec3& p) const;
};

/// Checks names, radii and that every point lies within `bounds`; throws Error naming `what`
/// and the offending trajectory and point.
void validate(const Plan& p, const Bounds& bounds, const std::string& what);

/// JSON text of a plan (schema "trephine-plan", version kPlanVersion).
std::string toJson(const Plan& p);
/// Parses a plan; throws Error naming `what` for bad JSON, another schema, an unknown version,
/// missing fields or wrong types.
Plan fromJson(const std::string& text, const std::string& what);
/// Atomic save (temporary name, then rename); throws Error naming the path.
void savePlan(const Plan& p, const std::string& path);
Plan loadPlan(const std::string& path, const Bounds& bounds = {});

/// 3D Slicer markups (`.mrk.json`, markups schema v1.0.3): one "Line" markup per complete
/// trajectory, control points labelled "entry" and "target", coordinateSystem "LPS".
std::string toMarkupsJson(const Plan& p);
/// Reads Slicer markups (Line markups with an entry and a target, or two-point fiducial lists).
/// Throws Error naming `what` for a coordinate system other than LPS, a missing control point,
/// or malformed JSON.
Plan fromMarkupsJson(const std::string& text, const std::string& what);
void exportMarkups(const Plan& p, const std::string& path);
Plan importMarkups(const std::string& path, const Bounds& bounds = {});

/// Human-readable summary: one line per trajectory (points, length, angles, craniotomy).
std::string describe(const Plan& p);

/// A plan being edited: every edit goes through apply(), which records the previous state for
/// undo, notifies listeners and autosaves (when an autosave path is set).
class PlanDocument : public UndoDocument<Plan> {
  public:
    const Plan& plan() const { return value(); }
    /// Autosaves the plan to `path` (atomically) after every edit; empty: none.
    void setAutosavePath(const std::string& path);
    const std::string& autosavePath() const { return m_autosave; }

  private:
    std::string m_autosave;
};

} // namespace trephine::plan
