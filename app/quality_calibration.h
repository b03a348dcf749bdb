// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The quality governor's trade tables on this machine: `trephine calibrate` renders the case's CT
/// with the 3D pane's own scene (VolumeScene: RigidVolumeMapper, the pane's lights and camera) at
/// each candidate setting of the skull's knobs and at the converged reference, and records each
/// setting's frame time and PSNR against the reference; the tables are cached per machine (GL
/// renderer and build) in the user's config folder, and shipped defaults stand in when there is
/// no cache. The governor (app/session/quality_governor.h) chooses from them.
#include <functional>
#include <memory>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "app/session/quality_governor.h"
#include "simulation/image/image.h"
#include "viewer/core/scenes.h"

class vtkRenderer;
class vtkRenderWindow;

namespace trephine::viewer {
struct RgbImage;
}

namespace trephine::app {

/// The governor's components for the 3D pane's skull: one table per mode.
inline constexpr const char* kSkullFvr = "skull.fvr";
inline constexpr const char* kSkullIso = "skull.iso";
const char* skullComponent(viewer::VolumeMode mode);

/// Sets the knobs a trade point names on the scene's mapper: sample_mm (sample distance),
/// jitter (steps), refine (0/1), substep_vox (≤ 0: sub-stepping off), whole_ray (0/1: the exact
/// isosurface's whole-ray brick traversal), image_sample (VTK's image
/// sample distance: the volume drawn at 1/v of the pixels, 1 … 8). Unknown knobs: Error.
void applyKnobs(viewer::VolumeScene& scene, const std::map<std::string, double>& knobs);

struct CalibrationOptions {
    int width = 192, height = 144; ///< small: costs scale with pixels, the feedback corrects the rest
    bool quick = false;            ///< fewer settings and a coarser reference (tests)
    /// Progress in [0, 1] with what is being measured.
    std::function<void(double, const std::string&)> progress;
};

/// Measures the skull's trade tables (FVR and, when the preset has isosurfaces, the refined
/// isosurface) on `ct` with `preset`. Needs an OpenGL context (throws Error without one).
std::vector<session::TradeTable> calibrateSkull(const Image& ct, const viewer::VolumePreset& preset, const CalibrationOptions& options);

/// PSNR (dB) of two 8-bit images of one size (infinite when equal); throws Error on a size mismatch.
double psnr(const viewer::RgbImage& a, const viewer::RgbImage& b);

/// What identifies the machine a table was measured on: the OpenGL renderer string and the build.
struct MachineKey {
    std::string renderer; ///< e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    std::string build;    ///< version and compiler
    std::string fileName() const; ///< "quality-<hash>.json"
};
/// The key of this process (opens a tiny off-screen window to ask OpenGL; throws Error without a display).
MachineKey currentMachine();

/// Tables as JSON (the cache's format): {"machine": {...}, "tables": [...]}.
std::string tablesToJson(const std::vector<session::TradeTable>& tables, const MachineKey& key);
/// Parses the cache; throws Error naming `where` and the problem (not JSON, a missing field, a bad value).
std::vector<session::TradeTable> tablesFromJson(const std::string& json, const std::string& where, MachineKey* key = nullptr);

/// The user's config folder for Trephine ($XDG_CONFIG_HOME/trephine, else ~/.config/trephine).
std::string configFolder();

/// Where the governor's tables come from, and what happened on the way.
struct LoadedTables {
    std::vector<session::TradeTable> tables;
    std::string origin;   ///< "cache <path>", "calibrated now", "shipped defaults"
    std::string message;  ///< for people: why it recalibrated or fell back (empty: nothing to say)
};
/// The cached tables of this machine; when the cache is missing, corrupt or from another machine
/// or build: calibrates (when `calibrate` is given) and writes the cache, saying why in
/// `message`; else the shipped defaults.
LoadedTables loadTables(const MachineKey& key, const std::string& folder, const std::function<std::vector<session::TradeTable>()>& calibrate);
/// Writes the cache atomically (temporary name, then rename); returns its path.
std::string saveTables(const std::vector<session::TradeTable>& tables, const MachineKey& key, const std::string& folder);
/// The tables that ship, measured on the development machine (llvmpipe, 192×144; costs in ms).
std::vector<session::TradeTable> shippedTables();
/// An off-screen 3D pane (VolumeScene, the pane's camera) under the governor, for tests and
/// `bench governor`: each frame() asks the governor, applies the knobs, renders once (timed, shader
/// rebuilds included, as a user would wait for them) and feeds the time back.
class GovernedPane {
  public:
    GovernedPane(const Image& ct, const viewer::VolumePreset& preset, viewer::VolumeMode mode, int width, int height,
                 std::vector<session::TradeTable> tables);
    ~GovernedPane();
    session::QualityGovernor& governor() { return m_governor; }
    viewer::VolumeScene& scene();
    vtkRenderer* renderer();
    vtkRenderWindow* window();
    /// Renders once as the scene stands (no governor), timed (ms).
    double renderOnce();
    /// Turns the camera about the volume's vertical axis (degrees; the interaction of a camera path).
    void azimuth(double degrees);
    struct Frame {
        session::GovernorChoice choice;
        double ms = 0;
    };
    Frame frame();
    /// The last frame's pixels.
    viewer::RgbImage capture();
    /// Renders with fixed knobs (no governor): twice, the second timed.
    viewer::RgbImage renderWith(const std::map<std::string, double>& knobs, double* ms);

  private:
    struct Impl;
    std::unique_ptr<Impl> m_impl;
    session::QualityGovernor m_governor;
};

/// Prints tables with their Pareto fronts marked (calibrate, render --budget-ms, bench governor).
void printTables(const std::vector<session::TradeTable>& tables);

} // namespace trephine::app

namespace CLI {
class App;
}
namespace trephine::app {
/// `trephine calibrate` (app/quality_cli.cpp).
void addQualityVerbs(CLI::App& app, int& rc);

} // namespace trephine::app
