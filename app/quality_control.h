// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The quality governor in the GUI: *View ▸ Quality* (on/off, a frame-rate target, the "Speed ⟷
/// Accuracy" slider, calibration of this machine) and a readout in the 3D pane (frame time,
/// predicted error in dB, the active settings). Before each render of the pane it sets the skull's
/// knobs for the budget; after it, it feeds the measured time back; while the camera moves it
/// holds the budget, and when the view has been still for a moment it refines frame by frame to
/// the converged setting.
#include <QElapsedTimer>
#include <QObject>
#include <QPointer>
#include <QString>

#include "app/quality_calibration.h"
#include "app/session/quality_governor.h"

class QAction;
class QActionGroup;
class QLabel;
class QMenu;
class QSlider;
class QTimer;

namespace trephine::viewer {
class VtkViewWidget;
class VolumeScene;
} // namespace trephine::viewer

namespace trephine::app {

class QualityController : public QObject {
    Q_OBJECT
  public:
    /// Governs `scene` drawn in `view`; adds its actions to `menu` (nullptr: no menu, e.g. the
    /// simulator's, which follows the 3D pane's settings through follow()). The tables: this
    /// machine's cache, else the shipped defaults (said in the readout's tooltip); never calibrates
    /// by itself.
    QualityController(viewer::VtkViewWidget* view, viewer::VolumeScene* scene, QMenu* menu, QObject* parent = nullptr);
    ~QualityController() override;

    /// The scene to govern from now on (nullptr: none; the simulator makes one per session).
    void setScene(viewer::VolumeScene* scene);
    /// Takes `leader`'s settings: on/off, budget, slider, and its tables when they are not the
    /// ones this controller already has.
    void follow(const QualityController& leader);
    /// The readout in the top right corner of the view instead of the top left.
    void setReadoutTopRight(bool on);
    void setEnabled(bool on);
    bool enabled() const { return m_enabled; }
    /// Frame budget in ms (session::kBestStillImage: best still image).
    void setBudgetMs(double ms);
    double budgetMs() const { return m_governor.budgetMs(); }
    void setSpeedAccuracy(double s); ///< 0 … 1
    /// The picture changes without an input event to this view (the simulator: a tool moved by a
    /// script or a haptic device, bone drilled away, the brain deformed): the view is not still,
    /// so the budget holds and no refining pass starts, as for the pointer's own interactions.
    void sceneChanged();
    /// Replaces the tables (a calibration, tests).
    void setTables(std::vector<session::TradeTable> tables, const QString& origin);
    session::QualityGovernor& governor() { return m_governor; }
    const session::GovernorChoice& lastChoice() const { return m_last; }
    QString readoutText() const;
    QString tablesOrigin() const { return m_origin; }
    /// Measures this machine's tables on `ct` now (with a progress dialog) and caches them.
    void calibrate(const Image& ct);
    /// The image calibrate() measures on (the open case's CT); nullptr: calibration disabled.
    void setCalibrationImage(const Image* ct);

  protected:
    bool eventFilter(QObject* watched, QEvent* event) override;

  private:
    void addMenu(QMenu* menu);
    void placeReadout();
    void beforeRender();
    void afterRender(double ms);
    void updateReadout();

    QPointer<viewer::VtkViewWidget> m_view; // the window deletes the pane before its children objects
    viewer::VolumeScene* m_scene;
    session::QualityGovernor m_governor;
    session::GovernorChoice m_last;
    bool m_enabled = true, m_choseThisFrame = false;
    double m_lastMs = 0;
    QString m_origin, m_message;
    QLabel* m_readout = nullptr;
    QTimer* m_still = nullptr;
    QElapsedTimer m_sinceInteraction;
    QAction* m_enable = nullptr;
    QAction* m_calibrate = nullptr;
    QActionGroup* m_targets = nullptr;
    QSlider* m_slider = nullptr;
    const Image* m_ct = nullptr;
    void* m_hooks = nullptr; // the render window observers' client data
    bool m_readoutRight = false;
    std::vector<session::TradeTable> m_measured; // the tables as given (the governor holds them interpolated)
    unsigned long m_startTag = 0, m_endTag = 0;
};

} // namespace trephine::app
