// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/quality_control.h"

#include <chrono>
#include <cmath>

#include <QActionGroup>
#include <QApplication>
#include <QEvent>
#include <QGuiApplication>
#include <QHBoxLayout>
#include <QLabel>
#include <QMenu>
#include <QMessageBox>
#include <QMouseEvent>
#include <QProgressDialog>
#include <QScreen>
#include <QSlider>
#include <QTimer>
#include <QWidgetAction>

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkGenericOpenGLRenderWindow.h>

#include "simulation/common/error.h"
#include "viewer/core/scenes.h"
#include "viewer/core/volume_preset.h"
#include "viewer/qt/vtk_view_widget.h"

namespace trephine::app {

namespace {
struct RenderHooks {
    QualityController* self;
    std::chrono::steady_clock::time_point t0;
};
} // namespace

QualityController::QualityController(viewer::VtkViewWidget* view, viewer::VolumeScene* scene, QMenu* menu, QObject* parent)
    : QObject(parent), m_view(view), m_scene(scene) {
    // This machine's cached tables, else the shipped defaults (calibration only when asked).
    std::string renderer;
    try {
        const MachineKey machine = currentMachine();
        renderer = machine.renderer;
        const LoadedTables t = loadTables(machine, configFolder(), {});
        m_governor.setTables(t.tables);
        m_measured = t.tables;
        m_origin = QString::fromStdString(t.origin);
        m_message = QString::fromStdString(t.message);
    } catch (const std::exception& e) {
        m_measured = shippedTables();
        m_governor.setTables(m_measured);
        m_origin = "shipped defaults";
        m_message = QString("the machine's tables could not be read: ") + e.what();
    }
    // The budget from the display's refresh (60 Hz where it does not say); with software OpenGL
    // (Mesa's llvmpipe: seconds a frame) the "2 Hz (software OpenGL)" target, as no setting meets
    // a display's refresh there and the cheapest is a poor picture.
    double hz = 60;
    if (const QScreen* s = QGuiApplication::primaryScreen(); s && s->refreshRate() > 1) hz = s->refreshRate();
    const bool software = renderer.find("llvmpipe") != std::string::npos || renderer.find("softpipe") != std::string::npos ||
                          renderer.find("SWR") != std::string::npos;
    m_governor.setBudgetMs(software ? 500.0 : 1000.0 / hz);

    if (menu) addMenu(menu);
    // The readout: top left of the pane (top right: setReadoutTopRight).
    m_readout = new QLabel(view);
    m_readout->setObjectName("qualityReadout");
    m_readout->setStyleSheet("QLabel { color: #e8e8e8; background: rgba(0,0,0,140); padding: 3px 6px; font-size: 11px; }");
    m_readout->setAttribute(Qt::WA_TransparentForMouseEvents);
    placeReadout();

    m_still = new QTimer(this);
    m_still->setSingleShot(true);
    m_still->setInterval(300);
    connect(m_still, &QTimer::timeout, this, [this] {
        m_governor.stillFor(m_sinceInteraction.elapsed() / 1000.0);
        if (m_enabled && !m_last.converged) m_view->requestRender();
    });
    m_sinceInteraction.start();
    view->installEventFilter(this);

    // Every render of the pane, the interactor's during a drag included, passes through these.
    auto* hooks = new RenderHooks{this, {}};
    auto start = vtkSmartPointer<vtkCallbackCommand>::New();
    start->SetClientData(hooks);
    start->SetCallback([](vtkObject*, unsigned long, void* client, void*) {
        auto* h = static_cast<RenderHooks*>(client);
        h->self->beforeRender();
        h->t0 = std::chrono::steady_clock::now();
    });
    auto end = vtkSmartPointer<vtkCallbackCommand>::New();
    end->SetClientData(hooks);
    end->SetCallback([](vtkObject*, unsigned long, void* client, void*) {
        auto* h = static_cast<RenderHooks*>(client);
        h->self->afterRender(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - h->t0).count());
    });
    m_hooks = hooks;
    m_startTag = view->renderWindow()->AddObserver(vtkCommand::StartEvent, start);
    m_endTag = view->renderWindow()->AddObserver(vtkCommand::EndEvent, end);
    updateReadout();
}

void QualityController::addMenu(QMenu* menu) {
    QMenu* q = menu->addMenu("&Quality");
    q->setObjectName("qualityMenu");
    m_enable = q->addAction("&Governed by the frame budget (3D pane)");
    m_enable->setObjectName("qualityGovernedAction");
    m_enable->setCheckable(true);
    m_enable->setChecked(true);
    connect(m_enable, &QAction::toggled, this, [this](bool on) { setEnabled(on); });
    q->addSection("Frame-rate target");
    auto* group = m_targets = new QActionGroup(q);
    group->setExclusionPolicy(QActionGroup::ExclusionPolicy::ExclusiveOptional);
    const std::pair<const char*, double> targets[] = {{"&90 Hz", 1000.0 / 90}, {"&60 Hz", 1000.0 / 60}, {"&30 Hz", 1000.0 / 30},
                                                      {"10 Hz", 100},         {"2 Hz (software OpenGL)", 500},
                                                      {"1 Hz", 1000},          {"&Best still image", session::kBestStillImage}};
    for (const auto& [label, ms] : targets) {
        QAction* a = q->addAction(label);
        a->setCheckable(true);
        a->setActionGroup(group);
        a->setChecked(std::abs(ms - m_governor.budgetMs()) < 0.5);
        a->setData(ms);
        connect(a, &QAction::triggered, this, [this, ms = ms] { setBudgetMs(ms); });
    }
    // The Speed ⟷ Accuracy slider, in the menu.
    auto* box = new QWidget(q);
    auto* lay = new QHBoxLayout(box);
    lay->setContentsMargins(24, 4, 12, 4);
    lay->addWidget(new QLabel("Speed", box));
    m_slider = new QSlider(Qt::Horizontal, box);
    m_slider->setObjectName("qualitySpeedAccuracy");
    m_slider->setRange(0, 100);
    m_slider->setValue(100);
    m_slider->setMinimumWidth(140);
    m_slider->setToolTip("How much of the frame budget above the cheapest setting may be spent");
    lay->addWidget(m_slider);
    lay->addWidget(new QLabel("Accuracy", box));
    auto* wa = new QWidgetAction(q);
    wa->setDefaultWidget(box);
    q->addAction(wa);
    connect(m_slider, &QSlider::valueChanged, this, [this](int v) { setSpeedAccuracy(v / 100.0); });
    q->addSeparator();
    m_calibrate = q->addAction("&Calibrate this machine…");
    m_calibrate->setObjectName("qualityCalibrateAction");
    m_calibrate->setEnabled(false);
    connect(m_calibrate, &QAction::triggered, this, [this] {
        if (m_ct) calibrate(*m_ct);
    });
}

QualityController::~QualityController() {
    if (m_view && m_view->renderWindow()) {
        m_view->renderWindow()->RemoveObserver(m_startTag);
        m_view->renderWindow()->RemoveObserver(m_endTag);
    }
    // (Without the pane, its render window and the observers went with it.)
    delete static_cast<RenderHooks*>(m_hooks);
}

void QualityController::setScene(viewer::VolumeScene* scene) {
    m_scene = scene;
    m_last = {};
    m_governor.resetFeedback();
    updateReadout();
}

void QualityController::follow(const QualityController& leader) {
    if (leader.tablesOrigin() != m_origin) setTables(leader.m_measured, leader.tablesOrigin());
    m_governor.setBudgetMs(leader.budgetMs());
    m_governor.setSpeedAccuracy(leader.m_governor.speedAccuracy());
    m_enabled = leader.enabled();
    m_governor.interacted();
    m_sinceInteraction.restart();
    updateReadout();
}

void QualityController::setReadoutTopRight(bool on) {
    m_readoutRight = on;
    placeReadout();
}

void QualityController::placeReadout() {
    if (!m_readout || !m_view) return;
    m_readout->move(m_readoutRight ? std::max(6, m_view->width() - m_readout->width() - 6) : 6, 6);
}

void QualityController::setEnabled(bool on) {
    if (!m_view) return;
    m_enabled = on;
    if (m_enable && m_enable->isChecked() != on) m_enable->setChecked(on);
    if (!on && m_scene) {
        // Back to the pane's fixed defaults (the View menu's sample distance takes over).
        m_scene->mapper()->SetImageSampleDistance(1.0f);
        m_scene->mapper()->SetSubStepping(true);
        m_scene->mapper()->SetSubStepVoxels(0.5);
        m_scene->setSampleDistance(0.5);
        m_scene->setMode(m_scene->mode()); // the mode's jitter
    }
    updateReadout();
    m_view->requestRender();
}

void QualityController::setBudgetMs(double ms) {
    m_governor.setBudgetMs(ms);
    if (m_targets) // the menu shows the target (none checked for a budget it does not list)
        for (QAction* a : m_targets->actions()) {
            const double d = a->data().toDouble();
            a->setChecked(std::isinf(ms) ? std::isinf(d) : std::abs(d - ms) < 0.5);
        }
    m_governor.interacted();
    m_sinceInteraction.restart();
    m_still->start();
    m_view->requestRender();
}

void QualityController::sceneChanged() {
    m_governor.interacted();
    m_sinceInteraction.restart();
    m_still->start();
}

void QualityController::setSpeedAccuracy(double s) {
    m_governor.setSpeedAccuracy(s);
    if (m_slider && std::abs(m_slider->value() - s * 100) > 0.5) m_slider->setValue(int(std::lround(s * 100)));
    m_governor.interacted();
    m_sinceInteraction.restart();
    m_still->start();
    m_view->requestRender();
}

void QualityController::setTables(std::vector<session::TradeTable> tables, const QString& origin) {
    m_measured = tables;
    m_governor.setTables(std::move(tables));
    m_governor.resetFeedback();
    m_origin = origin;
    m_message.clear();
    updateReadout();
    m_view->requestRender();
}

void QualityController::setCalibrationImage(const Image* ct) {
    m_ct = ct;
    if (m_calibrate) m_calibrate->setEnabled(ct != nullptr);
}

void QualityController::calibrate(const Image& ct) {
    QProgressDialog dlg("Measuring this machine's quality trade (about half a minute)…", QString(), 0, 100, m_view->window());
    dlg.setWindowTitle("Calibrate quality");
    dlg.setWindowModality(Qt::WindowModal);
    dlg.setMinimumDuration(0);
    dlg.setValue(0);
    CalibrationOptions o;
    o.progress = [&](double f, const std::string& what) {
        dlg.setLabelText(QString::fromStdString(what));
        dlg.setValue(int(f * 100));
        QApplication::processEvents(QEventLoop::ExcludeUserInputEvents);
    };
    try {
        std::vector<session::TradeTable> t = calibrateSkull(ct, viewer::builtinPreset("CT-Bone"), o);
        QString origin = "calibrated now";
        try {
            origin = "calibrated now, cached in " + QString::fromStdString(saveTables(t, currentMachine(), configFolder()));
        } catch (const Error& e) {
            origin = QString("calibrated now (not cached: %1)").arg(e.what());
        }
        setTables(std::move(t), origin);
    } catch (const std::exception& e) {
        QMessageBox::warning(m_view->window(), "Calibrate quality", QString("The calibration failed: %1").arg(e.what()));
    }
}

bool QualityController::eventFilter(QObject* watched, QEvent* event) {
    if (watched == m_view) {
        const QEvent::Type t = event->type();
        if (t == QEvent::MouseButtonPress || t == QEvent::Wheel || t == QEvent::KeyPress ||
            (t == QEvent::MouseMove && static_cast<QMouseEvent*>(event)->buttons() != Qt::NoButton)) {
            m_governor.interacted();
            m_sinceInteraction.restart();
            m_still->start();
        } else if (t == QEvent::Resize) {
            placeReadout();
        }
    }
    return QObject::eventFilter(watched, event);
}

void QualityController::beforeRender() {
    m_choseThisFrame = false;
    if (!m_enabled || !m_scene) return;
    const QSize dev = m_view->deviceSize();
    const char* comp = skullComponent(m_scene->mode());
    m_last = m_governor.next({{comp, double(dev.width()) * dev.height(), 1.0}});
    if (!m_last.point.empty() && m_last.point[0] >= 0) {
        applyKnobs(*m_scene, m_governor.table(comp)->points[std::size_t(m_last.point[0])].knobs);
        m_choseThisFrame = true;
    }
}

void QualityController::afterRender(double ms) {
    if (!m_choseThisFrame) return;
    m_governor.observeFrame(m_last, ms);
    m_lastMs = ms;
    updateReadout();
    // Still: the next, finer frame (one per event-loop turn, so input still gets through).
    if (m_sinceInteraction.elapsed() >= m_still->interval() && !m_last.converged) {
        m_governor.stillFor(m_sinceInteraction.elapsed() / 1000.0);
        QTimer::singleShot(0, m_view, [v = m_view] { v->requestRender(); });
    }
}

QString QualityController::readoutText() const {
    if (!m_enabled) return "quality: fixed settings (View ▸ Quality)";
    if (m_last.point.empty() || m_last.point[0] < 0) return "quality: no trade table for this mode";
    const session::TradeTable* t = m_governor.table(m_last.component[0]);
    const double user = m_governor.budgetMs();
    QString budget = std::isfinite(user) ? QString("budget %1 ms").arg(user, 0, 'f', 0) : QString("best still image");
    if (std::isfinite(user) && m_last.budgetMs > 1.01 * user) budget += " · still: refining";
    QString s = QString("%1 ms · %2 · predicted %3 dB%4\n%5")
                    .arg(m_lastMs, 0, 'f', 0)
                    .arg(budget)
                    .arg(m_last.predictedDb, 0, 'f', 1)
                    .arg(m_last.converged ? " (converged)" : "")
                    .arg(QString::fromStdString(t->points[std::size_t(m_last.point[0])].label));
    if (!m_last.fits) s += "\nno setting meets the budget: the cheapest";
    return s;
}

void QualityController::updateReadout() {
    if (!m_readout) return;
    m_readout->setText(readoutText());
    m_readout->setToolTip("Trade tables: " + m_origin + (m_message.isEmpty() ? QString() : "\n" + m_message));
    m_readout->adjustSize();
    placeReadout();
    m_readout->setVisible(true);
    m_readout->raise();
}

} // namespace trephine::app
