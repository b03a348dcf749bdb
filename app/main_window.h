// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The main window: three modes (Planning, Simulation, Style designer), menus, status bar, and
/// the four planning panes (axial, 3D, sagittal, coronal as in 3D Slicer's four-up layout).
#include <array>
#include <memory>
#include <optional>
#include <string>

#include <QMainWindow>
#include <QString>

#include "planning/risk/risk.h"
#include "app/session/craniotomy_setup.h"
#include "app/unfinished_session.h"
#include "planning/plan/plan.h"
#include "simulation/image/image.h"

class QStackedWidget;
class QLabel;
class QSlider;
class QDockWidget;
class QGridLayout;
class QComboBox;
class QDoubleSpinBox;
class QActionGroup;
class QAction;

namespace trephine::viewer {
class VtkViewWidget;
class VolumeScene;
class RigidVolumeMapper;
class SliceScene;
class BrainLayer;
} // namespace trephine::viewer

namespace trephine::stylefx {
class DesignerWidget;
}

namespace trephine::app {
class ClearancePlot;

class SimulationWidget;
class QualityController;
class ReportDialog;
class HistoryDialog;

enum class Mode { Planning = 0, Simulation = 1, StyleDesigner = 2 };
/// What a left click in a slice pane does.
enum class Placing { None = 0, Target = 1, Entry = 2 };

class MainWindow : public QMainWindow {
    Q_OBJECT
  public:
    explicit MainWindow(QWidget* parent = nullptr);
    ~MainWindow() override;

    /// Each returns false on failure, shows the error in a dialog (non-blocking) and keeps what
    /// was loaded before. `lastError()` holds the message.
    bool openCase(const QString& folder);
    bool openCt(const QString& file);
    bool openMri(const QString& file);
    bool saveScreenshot(const QString& file);
    QString lastError() const { return m_lastError; }

    void setMode(Mode m);
    Mode mode() const;
    QStringList modeNames() const;
    viewer::VtkViewWidget* view3d() const { return m_view3d; }
    viewer::VolumeScene* volumeScene() const { return m_volumeScene.get(); }
    QualityController* quality() const { return m_quality; }
    viewer::RigidVolumeMapper* volumeSceneMapper() const; ///< the 3D pane's skull mapper (tests)
    viewer::VtkViewWidget* sliceView(int i) const { return m_sliceViews[std::size_t(i)]; }
    const Image* ct() const { return m_ct ? &*m_ct : nullptr; }
    /// The brain of the open case drawn in the 3D pane by the tetrahedral ray caster (MRI under
    /// the deformable brain mesh), the skull cut away on the right. Needs a case with a brain
    /// model; false (with the reason in lastError()) otherwise.
    bool showBrainVolume(bool on, bool isosurface = false);
    const viewer::BrainLayer* brainLayer() const { return m_brainLayer.get(); }
    stylefx::DesignerWidget* styleDesigner() const { return m_designer; }
    /// View ▸ Styles: the designer's library shades the 3D pane and the simulator (on/off).
    void applyStyles(bool on);
    QAction* stylesAction() const { return m_stylesAction; }

    // ---- Planning: every edit goes through the plan document (undo/redo, autosave) ----------
    plan::PlanDocument& planDocument() { return m_plan; }
    viewer::SliceScene& sliceScene(int i) { return *m_sliceScenes[std::size_t(i)]; }
    viewer::VtkViewWidget* trajectoryView() const { return m_trajView; }
    void setPlacing(Placing p);
    Placing placing() const { return m_placing; }
    /// Adds a trajectory (named "Trajectory N") and selects it.
    void newTrajectory();
    /// Deletes the selected trajectory's `which` point (Target or Entry).
    void deletePoint(Placing which);
    /// The selected trajectory's point drawn within 8 device pixels of a slice pane position
    /// (widget coordinates), or Placing::None.
    Placing markerAt(int pane, const QPointF& widgetPos) const;
    void undo();
    void redo();
    bool savePlanAs(const QString& file);
    bool openPlan(const QString& file);
    bool exportMarkups(const QString& file);
    bool importMarkups(const QString& file);
    /// Moves the three slices through `p` (the linked crosshair).
    void setCrosshair(const glm::dvec3& p);
    /// Along-trajectory view: distance of its plane from the entry (mm).
    void setTrajectoryDepth(double mm);
    /// Hands the selected complete trajectory and its craniotomy to Simulation mode.
    bool startSimulation();
    /// Layouts as in 3D Slicer: four-up, one pane maximised (0–2 slices, 3 the 3D pane), or the
    /// 3D pane beside one slice.
    enum class Layout { FourUp, Maximised, ThreeDPlusSlice };
    void setLayout(Layout l, int pane = 3);
    Layout layout() const { return m_layout; }
    /// 3D pane: the first skin (−300 HU) or bone (≥ 250 HU) voxel along the view ray through
    /// the display point (device pixels, origin bottom-left); nullopt when the ray misses.
    std::optional<glm::dvec3> pick3d(double x, double y, bool bone) const;
    void selectTrajectory(int index);
    void setCraniotomyRadius(double mm);
    /// Shows the three slice planes in the 3D pane.
    void showSlicePlanesIn3d(bool on);
    const std::optional<plan::Trajectory>& simulationTrajectory() const { return m_simTrajectory; }
    SimulationWidget* simulationWidget() const { return m_simWidget; }
    /// A session on the open case that did not end (nullopt: none, or it was dealt with).
    const std::optional<UnfinishedSession>& unfinishedSession() const { return m_unfinished; }
    /// Replays the unfinished session to where it stopped (the drilled skull, the flap, the brain)
    /// and goes on live from there, recording on into the same journal.
    bool resumeUnfinishedSession();
    /// How openCase deals with an unfinished session: ask (a non-modal question), or answer
    /// beforehand (the command line's --resume / --set-aside, tests).
    enum class UnfinishedAnswer { Ask, Resume, SetAside };
    void setUnfinishedAnswer(UnfinishedAnswer a) { m_unfinishedAnswer = a; }
    /// Where the last resumed session's replay ended (s; < 0: none resumed).
    double resumedAt() const { return m_resumedAt; }
    /// Plan ▸ Suggest entry: the entry of greatest clearance within `withinMm`, one undoable edit.
    void suggestEntry(double withinMm);
    const ClearancePlot* clearancePlot() const { return m_clearancePlot; }
    const std::vector<risk::Structure>& riskStructures() const { return m_risk; }
    /// Plan ▸ Risk map on the head: the clearance of the straight path to the target from every
    /// point of the skull within `withinMm` of the selected entry, coloured on the 3D pane (kept
    /// up to date as the plan changes). False (reason in lastError()) without structures at risk
    /// or a complete trajectory; off removes it.
    bool showRiskMap(bool on, double withinMm = 40.0);
    /// The map on show (nullptr when off or not computed).
    const risk::RiskGrid* riskMapShown() const { return m_riskMapOn && m_riskGrid ? &*m_riskGrid : nullptr; }

    // ---- Training ----------------------------------------------------------------------------
    /// At the end of a session (on by default): its report built (a replay, with progress), the
    /// session kept in the case's history and the report opened. Off: only session_report.json.
    void setTrainingReports(bool on) { m_trainingReports = on; }
    /// The session that just finished into the history, its report opened; false when there is
    /// no case or no recording (or it failed: the reason in lastError()).
    bool recordFinishedSession();
    /// The report page of the last session recorded ("" before one).
    const QString& lastReportPath() const { return m_lastReportPath; }
    /// A report page in a dialog (non-modal; deleted on close).
    ReportDialog* openReport(const QString& htmlPath);
    /// Simulation ▸ Reports: pick one of the case's sessions.
    ReportDialog* chooseReport();
    /// Simulation ▸ History: the case's sessions, trends, comparison, reference.
    HistoryDialog* openHistory();

  private:
    bool m_trainingReports = true;
    QString m_lastReportPath;
    void buildMenus();
    QWidget* buildPlanningPage();
    void showCt();
    void showSlices(const Image* image, bool ctWindow);
    void fail(const QString& message);
    bool eventFilter(QObject* watched, QEvent* event) override;
    void buildPlanMenus();
    void planChanged();
    void showPlan(const plan::Plan& p);
    void renderSlices();
    void placeAt(const glm::dvec3& p);
    int paneOf(QObject* o) const;
    /// Where plan points may lie: the CT's voxel-centre box ± 1 mm.
    plan::Bounds planBounds() const;

    QStackedWidget* m_stack = nullptr;
    QActionGroup* m_modeGroup = nullptr;
    std::array<QAction*, 3> m_modeActions{};
    viewer::VtkViewWidget* m_view3d = nullptr;
    std::array<viewer::VtkViewWidget*, 3> m_sliceViews{};
    std::unique_ptr<viewer::VolumeScene> m_volumeScene;
    std::array<std::unique_ptr<viewer::SliceScene>, 3> m_sliceScenes;
    std::optional<Image> m_ct, m_mri;
    QualityController* m_quality = nullptr;
    std::vector<risk::Structure> m_risk; ///< the case's structures at risk (trajectories red within 3 mm)
    std::unique_ptr<risk::RiskMapper> m_riskMapper; ///< scores m_risk (on the GPU where there is one)
    bool m_riskMapOn = false;
    double m_riskMapMm = 40.0;
    QAction* m_riskMapAction = nullptr;
    std::optional<risk::RiskGrid> m_riskGrid;
    std::optional<std::pair<glm::dvec3, glm::dvec3>> m_riskGridFor; ///< the entry and target it was made for
    void updateRiskMap();
    std::optional<UnfinishedSession> m_unfinished;
    UnfinishedAnswer m_unfinishedAnswer = UnfinishedAnswer::Ask;
    bool m_resuming = false;
    session::SliceReconstruction m_sliceReconstruction = session::SliceReconstruction::AsScanned; ///< for the next session
    double m_resumedAt = -1.0;
    std::optional<drill::Trajectory> m_pendingPrelude;
    void offerUnfinishedSession();
    ClearancePlot* m_clearancePlot = nullptr;
    std::string m_caseFolder;
    std::unique_ptr<viewer::BrainLayer> m_brainLayer;
    QAction* m_brainAction = nullptr;
    QAction* m_stylesAction = nullptr;
    QString m_caseName, m_lastError;
    plan::PlanDocument m_plan;
    Placing m_placing = Placing::None;
    viewer::VtkViewWidget* m_trajView = nullptr;
    std::unique_ptr<viewer::SliceScene> m_trajScene;
    QSlider* m_trajSlider = nullptr;
    QDockWidget* m_trajDock = nullptr;
    QLabel* m_planLabel = nullptr;
    QLabel* m_simLabel = nullptr;
    SimulationWidget* m_simWidget = nullptr;
    stylefx::DesignerWidget* m_designer = nullptr;
    QAction *m_placeTarget = nullptr, *m_placeEntry = nullptr, *m_undo = nullptr, *m_redo = nullptr;
    std::optional<plan::Trajectory> m_simTrajectory;
    double m_trajDepth = -1.0;
    QPoint m_wlStart;
    double m_wlLevel = 0, m_wlWidth = 0;
    bool m_wlDrag = false;
    bool m_panDrag = false;
    bool m_planesIn3d = false;
    QPointF m_lastMouse;
    QPoint m_panStart;
    int m_dragPane = -1;
    Placing m_dragPoint = Placing::None;
    plan::Plan m_dragPlan;
    Layout m_layout = Layout::FourUp;
    QGridLayout* m_grid = nullptr;
    QComboBox* m_trajCombo = nullptr;
    QDoubleSpinBox* m_radiusSpin = nullptr;
};

} // namespace trephine::app
