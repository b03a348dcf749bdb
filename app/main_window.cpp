// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/main_window.h"
#include "app/quality_control.h"

#include "simulation/image/ray_march.h"

#include "app/simulation.h"
#include "app/simulation_widget.h"
#include "app/clearance_plot.h"
#include "app/unfinished_session.h"
#include "app/report_view.h"
#include "app/training_report.h"

#include <QAction>
#include <QActionGroup>
#include <QApplication>
#include <QFileDialog>
#include <QInputDialog>
#include <QProgressDialog>
#include <QFileInfo>
#include <QGridLayout>
#include <QLabel>
#include <QMenuBar>
#include <QMessageBox>
#include <QStackedWidget>
#include <QStatusBar>
#include <QSignalBlocker>
#include <QToolBar>
#include <QDockWidget>
#include <QKeyEvent>
#include <QMouseEvent>
#include <QSlider>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QHBoxLayout>
#include <QVBoxLayout>
#include <QWheelEvent>

#include <cmath>

#include <filesystem>

#include <vtkGenericRenderWindowInteractor.h>
#include <vtkCamera.h>
#include <vtkInteractorStyleUser.h>
#include <vtkRenderer.h>

#include "planning/brain/risk_structures.h"
#include "planning/brain/surface.h"
#include "planning/case/patient_case.h"
#include "simulation/common/atomic_file.h"
#include "stylefx/render/packed_styles.h"
#include "stylefx/ui/designer_widget.h"
#include "viewer/core/brain_layer.h"
#include "viewer/core/offscreen.h"
#include "viewer/core/volume_preset.h"
#include "viewer/core/scenes.h"
#include "viewer/qt/vtk_view_widget.h"

namespace trephine::app {

namespace {
constexpr std::array<SliceOrientation, 3> kOrientations{SliceOrientation::Axial, SliceOrientation::Sagittal,
                                                          SliceOrientation::Coronal};

} // namespace

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
    setWindowTitle("Trephine");
    resize(1280, 860);
    m_stack = new QStackedWidget(this);
    m_stack->addWidget(buildPlanningPage());
    {
        // Simulation: the craniotomy trainer (the skull drilled at 1 kHz, see SimulationWidget).
        auto* sim = new QWidget;
        auto* lay = new QVBoxLayout(sim);
        lay->setContentsMargins(0, 0, 0, 0);
        m_simLabel = new QLabel("No trajectory handed over yet (Plan ▸ Start simulation).");
        m_simLabel->setObjectName("simulationTrajectory");
        m_simLabel->setWordWrap(true);
        lay->addWidget(m_simLabel);
        m_simWidget = new SimulationWidget(sim);
        m_simWidget->setObjectName("simulationWidget");
        lay->addWidget(m_simWidget, 1);
        connect(m_simWidget, &SimulationWidget::backToPlanning, this, [this] {
            if (m_simWidget->running()) m_simWidget->finish();
            if (isFullScreen()) showNormal();
            setMode(Mode::Planning);
        });
        connect(m_simWidget, &SimulationWidget::finished, this, [this](const QString& text) {
            m_simLabel->setText("Session finished. " + text);
            statusBar()->showMessage("Session finished: the report is in the case folder (session_report.json)");
            if (m_trainingReports) recordFinishedSession();
        });
        m_stack->addWidget(sim);
    }
    m_designer = new stylefx::DesignerWidget;
    m_designer->setObjectName("styleDesigner");
    m_stack->addWidget(m_designer);
    setCentralWidget(m_stack);
    buildMenus();
    buildPlanMenus();
    m_plan.addListener([this](const plan::Plan&) { planChanged(); });
    statusBar()->showMessage("No case loaded: File ▸ Open case… or Open CT…");
}

MainWindow::~MainWindow() = default;

void MainWindow::buildMenus() {
    QMenu* file = menuBar()->addMenu("&File");
    file->addAction("Open &CT…", this, [this] {
        const QString f = QFileDialog::getOpenFileName(this, "Open CT", {},
                                                       "Scans (*.inv3 *.nii *.nii.gz *.nrrd *.nhdr *.mha *.mhd);;All files (*)");
        if (!f.isEmpty()) openCt(f);
    });
    file->addAction("Open &MRI…", this, [this] {
        const QString f = QFileDialog::getOpenFileName(this, "Open MRI", {}, "Scans (*.nii *.nii.gz *.nrrd *.nhdr *.mha *.mhd);;All files (*)");
        if (!f.isEmpty()) openMri(f);
    });
    file->addAction("Open c&ase…", this, [this] {
        const QString d = QFileDialog::getExistingDirectory(this, "Open case folder");
        if (!d.isEmpty()) openCase(d);
    });
    file->addSeparator();
    file->addAction("Save &screenshot…", this, [this] {
        const QString f = QFileDialog::getSaveFileName(this, "Save screenshot", "trephine.png", "PNG (*.png)");
        if (!f.isEmpty()) saveScreenshot(f);
    });
    file->addSeparator();
    file->addAction("&Quit", QKeySequence::Quit, this, &QWidget::close);

    QToolBar* modes = addToolBar("Modes");
    modes->setObjectName("modes");
    m_modeGroup = new QActionGroup(this);
    const std::array<QString, 3> names{"Planning", "Simulation", "Style designer"};
    QMenu* view = menuBar()->addMenu("&Mode");
    for (int i = 0; i < 3; ++i) {
        QAction* a = new QAction(names[std::size_t(i)], this);
        a->setCheckable(true);
        a->setShortcut(QKeySequence(Qt::CTRL | Qt::Key(Qt::Key_1 + i)));
        connect(a, &QAction::triggered, this, [this, i] { setMode(Mode(i)); });
        m_modeGroup->addAction(a);
        modes->addAction(a);
        view->addAction(a);
        m_modeActions[std::size_t(i)] = a;
    }
    m_modeActions[0]->setChecked(true);

    QMenu* viewMenu = menuBar()->addMenu("&View");
    m_brainAction = viewMenu->addAction("&Brain volume (tetrahedral ray caster)");
    m_brainAction->setCheckable(true);
    m_brainAction->setObjectName("brainVolumeAction");
    connect(m_brainAction, &QAction::toggled, this, [this](bool on) { showBrainVolume(on); });
    QAction* brainIso = viewMenu->addAction("Brain as &isosurface");
    brainIso->setCheckable(true);
    connect(brainIso, &QAction::toggled, this, [this](bool iso) {
        if (m_brainLayer) showBrainVolume(true, iso);
    });

    viewMenu->addSeparator();
    // Lit-sphere styles (the style designer's library, one coherent light): the 3D pane's skin
    // and skull, the simulator's skull and brain. Follows every edit in the designer.
    m_stylesAction = viewMenu->addAction("&Styles (the style designer's library)");
    m_stylesAction->setCheckable(true);
    m_stylesAction->setObjectName("stylesAction");
    connect(m_stylesAction, &QAction::toggled, this, [this](bool on) { applyStyles(on); });
    connect(m_designer, &stylefx::DesignerWidget::libraryChanged, this, [this] {
        if (m_stylesAction->isChecked()) applyStyles(true);
    });
    // The skull in 3D: full volume rendering (jittered) or the preset's refined isosurface.
    QAction* skullIso = viewMenu->addAction("Skull as refined &surface (isosurface)");
    skullIso->setCheckable(true);
    skullIso->setObjectName("skullIsoAction");
    connect(skullIso, &QAction::toggled, this, [this](bool iso) {
        m_volumeScene->setMode(iso ? viewer::VolumeMode::Isosurface : viewer::VolumeMode::Composite);
        m_view3d->requestRender();
    });
    QAction* refine = viewMenu->addAction("Refine the &surface intersection");
    refine->setCheckable(true);
    refine->setChecked(true);
    refine->setObjectName("refineAction");
    connect(refine, &QAction::toggled, this, [this](bool on) {
        m_quality->setEnabled(false); // a fixed choice: the governor steps aside
        m_volumeScene->mapper()->SetRefinement(on);
        m_view3d->requestRender();
    });
    QMenu* steps = viewMenu->addMenu("3D sample &distance");
    for (double mm : {0.25, 0.5, 1.0, 2.0})
        steps->addAction(QString("%1 mm").arg(mm), this, [this, mm] {
            m_quality->setEnabled(false); // a fixed choice: the governor steps aside
            m_volumeScene->setSampleDistance(mm);
            m_view3d->requestRender();
        });

    // The 3D pane's quality from a frame budget and this machine's measured trade tables.
    m_quality = new QualityController(m_view3d, m_volumeScene.get(), viewMenu, this);

    // Training: each session's report and the trainee's history on the case.
    QMenu* simMenu = menuBar()->addMenu("&Simulation");
    simMenu->addAction("&Reports…", this, [this] { chooseReport(); });
    simMenu->addAction("&History…", this, [this] { openHistory(); });
    simMenu->addSeparator();
    // The CT across thick slices for the next session (drill and picture alike); measured in
    // README "The skull on screen".
    QMenu* slices = simMenu->addMenu("CT across thick &slices (next session)");
    slices->setObjectName("sliceReconstructionMenu");
    auto* group = new QActionGroup(slices);
    const std::pair<const char*, session::SliceReconstruction> choices[] = {
        {"&As scanned (trilinear)", session::SliceReconstruction::AsScanned},
        {"&B-spline across slices", session::SliceReconstruction::BSpline},
        {"&Catmull-Rom across slices", session::SliceReconstruction::CatmullRom},
        {"&Shape-based (experimental: fewer rings, specks on thin bone)", session::SliceReconstruction::ShapeBased}};
    for (const auto& [label, r] : choices) {
        QAction* a = slices->addAction(label);
        a->setCheckable(true);
        a->setChecked(r == m_sliceReconstruction);
        a->setData(QString::fromStdString(session::toString(r)));
        group->addAction(a);
        connect(a, &QAction::triggered, this, [this, r = r] { m_sliceReconstruction = r; });
    }

    QMenu* help = menuBar()->addMenu("&Help");
    help->addAction("&About Trephine", this, [this] {
        QMessageBox::about(this, "About Trephine",
                           "<b>Trephine</b> " + QString(TREPHINE_VERSION) +
                               "<p>Neurosurgery planning and simulation: four-pane CT planning of entry, target "
                               "and craniotomy; a craniotomy trainer with a 6-DoF device; a lit-sphere style "
                               "designer.</p><p>Not a certified medical device: for research and training.</p>");
    });
}

QWidget* MainWindow::buildPlanningPage() {
    auto* page = new QWidget;
    auto* grid = new QGridLayout(page);
    m_grid = grid;
    grid->setContentsMargins(2, 2, 2, 2);
    grid->setSpacing(2);
    m_view3d = new viewer::VtkViewWidget(page);
    m_view3d->setObjectName("view3d");
    m_volumeScene = std::make_unique<viewer::VolumeScene>(m_view3d->renderer());
    // Slicer's four-up: axial top-left, 3D top-right, sagittal bottom-left, coronal bottom-right.
    const std::array<std::pair<int, int>, 3> cells{{{0, 0}, {1, 0}, {1, 1}}};
    for (std::size_t i = 0; i < 3; ++i) {
        auto* v = new viewer::VtkViewWidget(page);
        v->setObjectName(QString("view_") + toString(kOrientations[i]));
        // Slices are resliced by us at true aspect; no camera rotation in these panes.
        v->interactor()->SetInteractorStyle(vtkSmartPointer<vtkInteractorStyleUser>::New());
        m_sliceViews[i] = v;
        m_sliceScenes[i] = std::make_unique<viewer::SliceScene>(v->renderer(), kOrientations[i]);
        connect(v, &viewer::VtkViewWidget::deviceResized, this, [this, i](int w, int h) {
            m_sliceScenes[i]->update(w, h);
            m_sliceViews[i]->requestRender();
        });
        v->installEventFilter(this);
        v->setMouseTracking(true);
        grid->addWidget(v, cells[i].first, cells[i].second);
    }
    grid->addWidget(m_view3d, 0, 1);
    m_view3d->installEventFilter(this);
    return page;
}

void MainWindow::setMode(Mode m) {
    m_stack->setCurrentIndex(int(m));
    if (m_trajDock) m_trajDock->setVisible(m == Mode::Planning); // the planning dock belongs to planning
    m_modeActions[std::size_t(m)]->setChecked(true);
}

Mode MainWindow::mode() const { return Mode(m_stack->currentIndex()); }

QStringList MainWindow::modeNames() const {
    QStringList out;
    for (QAction* a : m_modeActions) out << a->text();
    return out;
}

void MainWindow::fail(const QString& message) {
    m_lastError = message;
    statusBar()->showMessage("Error: " + message.section('\n', 0, 0));
    auto* box = new QMessageBox(QMessageBox::Critical, "Trephine", message, QMessageBox::Ok, this);
    box->setObjectName("errorDialog");
    box->setAttribute(Qt::WA_DeleteOnClose);
    box->open(); // window-modal, does not block the event loop
}

void MainWindow::showSlices(const Image* image, bool ctWindow) {
    for (std::size_t i = 0; i < 3; ++i) {
        m_sliceScenes[i]->setImage(image);
        if (image) {
            if (ctWindow) {
                m_sliceScenes[i]->setWindow(viewer::kCtWindowPresets[0].level, viewer::kCtWindowPresets[0].width);
            } else {
                auto [lo, hi] = image->valueRange();
                m_sliceScenes[i]->setWindow(0.5 * (lo + hi), std::max(hi - lo, 1.0));
            }
        }
        const QSize s = m_sliceViews[i]->deviceSize();
        m_sliceScenes[i]->update(s.width(), s.height());
        m_sliceViews[i]->requestRender();
    }
}

viewer::RigidVolumeMapper* MainWindow::volumeSceneMapper() const { return m_volumeScene->mapper(); }

void MainWindow::showCt() {
    if (m_quality) m_quality->setCalibrationImage(m_ct ? &*m_ct : nullptr);
    if (m_designer) m_designer->setPreviewVolume(m_ct ? &*m_ct : nullptr);
    m_volumeScene->setImage(*m_ct, viewer::builtinPreset("CT-Bone"));
    m_volumeScene->resetCamera();
    m_view3d->requestRender();
    showSlices(&*m_ct, true);
    const auto& g = m_ct->geometry();
    statusBar()->showMessage(QString("%1 — CT %2×%3×%4, %5×%6×%7 mm")
                                 .arg(m_caseName)
                                 .arg(g.dims.x).arg(g.dims.y).arg(g.dims.z)
                                 .arg(g.spacing.x, 0, 'f', 3).arg(g.spacing.y, 0, 'f', 3).arg(g.spacing.z, 0, 'f', 2));
}

bool MainWindow::openCase(const QString& folder) {
    try {
        PatientCase c = PatientCase::open(folder.toStdString());
        Image ct = c.ct();
        std::optional<Image> mri;
        if (c.hasMri()) mri = c.mri();
        std::vector<risk::Structure> structures;
        try {
            structures = brain::loadRiskStructures(c);
        } catch (const std::exception& e) { // the case opens without them; the user is told
            statusBar()->showMessage(QString::fromStdString(e.what()));
        }
        m_ct = std::move(ct);
        m_mri = std::move(mri);
        m_riskMapper.reset(); // it points into m_risk
        m_riskGrid.reset();
        m_riskGridFor.reset();
        m_risk = std::move(structures);
        if (!m_risk.empty()) m_riskMapper = std::make_unique<risk::RiskMapper>(m_risk);
        m_caseName = QString::fromStdString(c.name());
        if (m_brainLayer) showBrainVolume(false);
        m_caseFolder = c.folder();
        showCt();
        // The case's plan: restored exactly if there is one, autosaved after every edit.
        const std::string planPath = c.planPath();
        m_plan.setAutosavePath({});
        plan::Plan restored;
        restored.caseName = c.name();
        std::string autosave = planPath;
        if (std::filesystem::exists(planPath)) {
            try {
                restored = plan::loadPlan(planPath);
            } catch (const std::exception& e) {
                // Never overwrite a plan we could not read: edits go beside it.
                autosave = (std::filesystem::path(m_caseFolder) / "plan.unsaved.json").string();
                fail(QString::fromStdString(e.what()) + "\nThe plan was left as it is; new edits are autosaved to " +
                     QString::fromStdString(autosave) + ".");
            }
        }
        m_plan.reset(restored);
        m_plan.setAutosavePath(autosave);
        setWindowTitle("Trephine — " + m_caseName);
        // A session that did not end (the app was killed mid-session): offer to go on from it.
        m_unfinished = findUnfinishedSession(m_caseFolder);
        if (m_unfinished) offerUnfinishedSession();
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

// ---- Planning ---------------------------------------------------------------------------------

void MainWindow::buildPlanMenus() {
    QMenu* edit = menuBar()->addMenu("&Edit");
    m_undo = edit->addAction("&Undo", QKeySequence::Undo, this, [this] { undo(); });
    m_redo = edit->addAction("&Redo", QKeySequence::Redo, this, [this] { redo(); });
    m_undo->setEnabled(false);
    m_redo->setEnabled(false);

    QMenu* pm = menuBar()->addMenu("&Plan");
    pm->addAction("&New trajectory", this, [this] { newTrajectory(); });
    m_placeTarget = pm->addAction("Place &target (click a slice)", this, [this](bool on) { setPlacing(on ? Placing::Target : Placing::None); });
    m_placeEntry = pm->addAction("Place &entry (click a slice)", this, [this](bool on) { setPlacing(on ? Placing::Entry : Placing::None); });
    m_placeTarget->setCheckable(true);
    m_placeEntry->setCheckable(true);
    m_placeTarget->setShortcut(QKeySequence("T"));
    m_placeEntry->setShortcut(QKeySequence("E"));
    pm->addAction("Delete target", this, [this] { deletePoint(Placing::Target); });
    pm->addAction("Delete entry", this, [this] { deletePoint(Placing::Entry); });
    pm->addAction("S&uggest entry (greatest clearance within 15 mm)", this, [this] { suggestEntry(15.0); });
    m_riskMapAction = pm->addAction("&Risk map on the head (within 40 mm of the entry)");
    m_riskMapAction->setObjectName("riskMapAction");
    m_riskMapAction->setCheckable(true);
    connect(m_riskMapAction, &QAction::toggled, this, [this](bool on) {
        if (on != m_riskMapOn && !showRiskMap(on)) fail(m_lastError);
    });
    pm->addSeparator();
    pm->addAction("&Open plan…", this, [this] {
        const QString f = QFileDialog::getOpenFileName(this, "Open plan", {}, "Plans (*.json);;All files (*)");
        if (!f.isEmpty()) openPlan(f);
    });
    pm->addAction("&Save plan as…", this, [this] {
        const QString f = QFileDialog::getSaveFileName(this, "Save plan", PatientCase::kPlanFile, "Plans (*.json)");
        if (!f.isEmpty()) savePlanAs(f);
    });
    pm->addAction("E&xport 3D Slicer markups…", this, [this] {
        const QString f = QFileDialog::getSaveFileName(this, "Export markups", "plan.mrk.json", "Slicer markups (*.mrk.json)");
        if (!f.isEmpty()) exportMarkups(f);
    });
    pm->addAction("&Import 3D Slicer markups…", this, [this] {
        const QString f = QFileDialog::getOpenFileName(this, "Import markups", {}, "Slicer markups (*.mrk.json *.json)");
        if (!f.isEmpty()) importMarkups(f);
    });
    pm->addSeparator();
    pm->addAction("Start &simulation", this, [this] { startSimulation(); });
    QMenu* lm = menuBar()->addMenu("&Layout");
    QAction* planesAct = lm->addAction("Slice &planes in 3D");
    planesAct->setCheckable(true);
    connect(planesAct, &QAction::toggled, this, [this](bool on) { showSlicePlanesIn3d(on); });
    lm->addSeparator();
    lm->addAction("&Four-up", this, [this] { setLayout(Layout::FourUp); });
    lm->addAction("&3D maximised", this, [this] { setLayout(Layout::Maximised, 3); });
    lm->addAction("&Axial maximised", this, [this] { setLayout(Layout::Maximised, 0); });
    lm->addAction("3D + a&xial", this, [this] { setLayout(Layout::ThreeDPlusSlice, 0); });
    lm->addAction("3D + &sagittal", this, [this] { setLayout(Layout::ThreeDPlusSlice, 1); });
    lm->addAction("3D + &coronal", this, [this] { setLayout(Layout::ThreeDPlusSlice, 2); });
    QMenu* wl = menuBar()->addMenu("&Window/level");
    for (const viewer::WindowPreset& w : viewer::kCtWindowPresets)
        wl->addAction(QString("%1 (L %2, W %3 HU)").arg(w.name).arg(w.level).arg(w.width), this, [this, w] {
            for (auto& sc : m_sliceScenes) sc->setWindow(w.level, w.width);
            renderSlices();
        });

    // The along-trajectory (probe's-eye) view, scrolled from entry to target.
    m_trajDock = new QDockWidget("Along trajectory", this);
    m_trajDock->setObjectName("trajectoryDock");
    auto* box = new QWidget;
    auto* lay = new QVBoxLayout(box);
    lay->setContentsMargins(2, 2, 2, 2);
    m_trajView = new viewer::VtkViewWidget(box);
    m_trajView->setObjectName("view_trajectory");
    m_trajView->setMinimumSize(260, 260);
    m_trajView->interactor()->SetInteractorStyle(vtkSmartPointer<vtkInteractorStyleUser>::New());
    m_trajScene = std::make_unique<viewer::SliceScene>(m_trajView->renderer(), SliceOrientation::Coronal);
    connect(m_trajView, &viewer::VtkViewWidget::deviceResized, this, [this](int, int) { planChanged(); });
    m_trajSlider = new QSlider(Qt::Horizontal);
    m_trajSlider->setObjectName("trajectoryDepth");
    m_trajSlider->setRange(0, 1000);
    connect(m_trajSlider, &QSlider::valueChanged, this, [this](int v) {
        const plan::Trajectory* t = m_plan.plan().current();
        if (t && t->complete()) setTrajectoryDepth(t->lengthMm() * v / 1000.0);
    });
    m_trajCombo = new QComboBox;
    m_trajCombo->setObjectName("trajectoryChooser");
    connect(m_trajCombo, &QComboBox::currentIndexChanged, this, [this](int i) { selectTrajectory(i); });
    m_radiusSpin = new QDoubleSpinBox;
    m_radiusSpin->setObjectName("craniotomyRadius");
    m_radiusSpin->setRange(3.0, 60.0);
    m_radiusSpin->setSuffix(" mm");
    m_radiusSpin->setValue(15.0);
    connect(m_radiusSpin, &QDoubleSpinBox::valueChanged, this, [this](double v) { setCraniotomyRadius(v); });
    auto* row = new QHBoxLayout;
    row->addWidget(new QLabel("Trajectory:"));
    row->addWidget(m_trajCombo, 1);
    row->addWidget(new QLabel("Craniotomy radius:"));
    row->addWidget(m_radiusSpin);
    lay->addLayout(row);
    m_planLabel = new QLabel("No trajectory: Plan ▸ Place target, then Place entry, and click in a slice.");
    m_planLabel->setObjectName("planSummary");
    m_planLabel->setWordWrap(true);
    lay->addWidget(m_trajView, 1);
    lay->addWidget(new QLabel("Depth from entry to target:"));
    lay->addWidget(m_trajSlider);
    m_clearancePlot = new ClearancePlot(box);
    lay->addWidget(m_clearancePlot);
    lay->addWidget(m_planLabel);
    m_trajDock->setWidget(box);
    addDockWidget(Qt::RightDockWidgetArea, m_trajDock);
}

void MainWindow::setPlacing(Placing p) {
    m_placing = p;
    {
        const QSignalBlocker a(m_placeTarget), b(m_placeEntry);
        m_placeTarget->setChecked(p == Placing::Target);
        m_placeEntry->setChecked(p == Placing::Entry);
    }
    statusBar()->showMessage(p == Placing::Target  ? "Click in a slice to place the target"
                             : p == Placing::Entry ? "Click in a slice to place the entry"
                                                   : "Click in a slice to move the crosshair");
}

void MainWindow::newTrajectory() {
    plan::Plan p = m_plan.plan();
    plan::Trajectory t;
    t.name = p.freshName();
    p.trajectories.push_back(t);
    p.selected = int(p.trajectories.size()) - 1;
    m_plan.apply(p, "new trajectory");
}

void MainWindow::deletePoint(Placing which) {
    plan::Plan p = m_plan.plan();
    plan::Trajectory* t = p.current();
    if (!t) return;
    (which == Placing::Target ? t->target : t->entry).reset();
    m_plan.apply(p, which == Placing::Target ? "delete target" : "delete entry");
}

bool MainWindow::showRiskMap(bool on, double withinMm) {
    m_riskMapOn = false;
    if (on) {
        const plan::Trajectory* t = m_plan.plan().current();
        if (!m_ct || !t || !t->complete() || !(t->lengthMm() > 0)) m_lastError = "Risk map: place a target and an entry first.";
        else if (m_risk.empty() || !m_riskMapper)
            m_lastError = "Risk map: the case has no structures at risk (run 'trephine case risk --case " + QString::fromStdString(m_caseFolder) + "').";
        else {
            m_riskMapOn = true;
            m_riskMapMm = withinMm;
            m_riskGridFor.reset();
        }
    }
    {
        const QSignalBlocker b(m_riskMapAction);
        m_riskMapAction->setChecked(m_riskMapOn);
    }
    updateRiskMap();
    return m_riskMapOn == on;
}

void MainWindow::updateRiskMap() {
    const plan::Trajectory* t = m_plan.plan().current();
    const bool live = m_riskMapOn && m_ct && m_riskMapper && t && t->complete() && t->lengthMm() > 0;
    if (!live) {
        if (m_riskGrid) m_volumeScene->setClearanceMap({}, {}, 0, {}, risk::kMarginMm);
        m_riskGrid.reset();
        m_riskGridFor.reset();
        m_view3d->requestRender();
        return;
    }
    const std::pair<glm::dvec3, glm::dvec3> key{*t->entry, *t->target};
    if (m_riskGridFor && m_riskGridFor->first == key.first && m_riskGridFor->second == key.second) return; // unchanged
    // On the bone's outer surface (what the 3D pane shows), every 1 mm within the radius.
    const Image& ct = *m_ct;
    m_riskGrid = risk::riskGridAround(*t->entry, *t->target, m_risk, risk::kToolRadiusMm, m_riskMapMm, 1.0,
                                      [&ct](const glm::dvec3& q) { return ct.samplePatient(q, hu::kAir) >= hu::kBone; }, {}, m_riskMapper.get());
    m_riskGridFor = key;
    // Lifted 1.5 mm off the bone along each path so that the volume's surface does not hide it.
    std::vector<glm::dvec3> lifted = m_riskGrid->points;
    std::size_t n = 0;
    for (std::size_t i = 0; i < lifted.size(); ++i)
        if (m_riskGrid->valid[i]) lifted[i] += 1.5 * glm::normalize(lifted[i] - *t->target), ++n;
    m_volumeScene->setClearanceMap(lifted, m_riskGrid->valid, 2 * m_riskGrid->n + 1, m_riskGrid->clearanceMm, risk::kMarginMm);
    m_view3d->requestRender();
    float best = -1e9f;
    for (std::size_t i = 0; i < lifted.size(); ++i)
        if (m_riskGrid->valid[i]) best = std::max(best, m_riskGrid->clearanceMm[i]);
    statusBar()->showMessage(QString("Risk map: %1 entries on the skull within %2 mm, the best path clears by %3 mm; scored in %4 s on %5")
                                 .arg(n).arg(m_riskMapMm, 0, 'f', 0).arg(double(best), 0, 'f', 1).arg(m_riskGrid->seconds, 0, 'f', 2)
                                 .arg(QString::fromStdString(m_riskMapper->backendName())));
}

void MainWindow::suggestEntry(double withinMm) {
    plan::Plan p = m_plan.plan();
    plan::Trajectory* t = p.current();
    if (!m_ct || !t || !t->complete()) return fail("Suggest entry: place a target and an entry first.");
    if (m_risk.empty())
        return fail("Suggest entry: the case has no structures at risk (run 'trephine case risk --case " + QString::fromStdString(m_caseFolder) +
                    "').");
    // On the surface the current entry sits on: the bone, or the skin.
    const auto sug = risk::suggestEntry(*t->entry, *t->target, m_risk, risk::kToolRadiusMm, withinMm, risk::surfaceOfEntry(*m_ct, *t->entry),
                                        1.0, m_riskMapper.get());
    if (!sug) return fail("Suggest entry: no candidate entry on the head within " + QString::number(withinMm) + " mm.");
    char msg[240];
    if (sug->movedMm < 0.05) {
        std::snprintf(msg, sizeof msg, "The entry already has the greatest clearance within %.0f mm: %.1f mm (%s).", withinMm,
                      sug->current.clearanceMm, sug->current.structure.c_str());
        statusBar()->showMessage(msg);
        return;
    }
    t->entry = sug->entry;
    m_plan.apply(p, "suggest entry");
    std::snprintf(msg, sizeof msg, "Suggested entry %.1f mm away: clearance %.1f mm (%s) instead of %.1f mm (%s).", sug->movedMm,
                  sug->clearance.clearanceMm, sug->clearance.structure.c_str(), sug->current.clearanceMm, sug->current.structure.c_str());
    statusBar()->showMessage(msg);
}

Placing MainWindow::markerAt(int pane, const QPointF& pos) const {
    const plan::Trajectory* t = m_plan.plan().current();
    if (!t || pane < 0 || pane > 2) return Placing::None;
    const auto* v = m_sliceViews[std::size_t(pane)];
    const double dpr = v->devicePixelRatioF();
    const glm::dvec2 at(pos.x() * dpr, double(v->deviceSize().height()) - pos.y() * dpr);
    for (const auto& [which, pt] : {std::pair{Placing::Target, t->target}, std::pair{Placing::Entry, t->entry}}) {
        if (!pt) continue;
        const glm::dvec3 s2 = m_sliceScenes[std::size_t(pane)]->patientToDisplay(*pt);
        if (glm::length(glm::dvec2(s2) - at) <= 8.0 && std::abs(s2.z) <= 3.0) return which;
    }
    return Placing::None;
}

void MainWindow::placeAt(const glm::dvec3& q) {
    if (m_ct) {
        const auto [lo, hi] = m_ct->geometry().patientBounds();
        if (glm::any(glm::lessThan(q, lo - 1.0)) || glm::any(glm::greaterThan(q, hi + 1.0))) {
            statusBar()->showMessage(QString("(%1, %2, %3) mm is outside the CT: the point was not placed")
                                         .arg(q.x, 0, 'f', 1).arg(q.y, 0, 'f', 1).arg(q.z, 0, 'f', 1));
            return;
        }
    }
    plan::Plan p = m_plan.plan();
    if (!p.current()) {
        plan::Trajectory t;
        t.name = p.freshName();
        p.trajectories.push_back(t);
        p.selected = int(p.trajectories.size()) - 1;
    }
    plan::Trajectory* t = p.current();
    (m_placing == Placing::Target ? t->target : t->entry) = q;
    if (m_ct) p.caseName = m_caseName.toStdString();
    m_plan.apply(p, m_placing == Placing::Target ? "place target" : "place entry");
    // Target first, then the entry: the usual order of a planner.
    if (m_placing == Placing::Target && !t->entry) setPlacing(Placing::Entry);
    else setPlacing(Placing::None);
}

void MainWindow::undo() { m_plan.undo(); }
void MainWindow::redo() { m_plan.redo(); }

void MainWindow::setCrosshair(const glm::dvec3& p) {
    for (auto& sc : m_sliceScenes) sc->setCursor(p);
    renderSlices();
}

void MainWindow::renderSlices() {
    for (std::size_t i = 0; i < 3; ++i) {
        const QSize s = m_sliceViews[i]->deviceSize();
        m_sliceScenes[i]->update(s.width(), s.height());
        m_sliceViews[i]->requestRender();
    }
    if (m_planesIn3d) {
        std::vector<std::pair<SlicePlane, std::array<double, 3>>> planes;
        for (std::size_t i = 0; i < 3; ++i)
            planes.push_back({standardPlane(kOrientations[i], m_sliceScenes[i]->cursor()), viewer::paneColour(kOrientations[i])});
        m_volumeScene->setSlicePlanes(planes);
        m_view3d->requestRender();
    }
}

void MainWindow::showSlicePlanesIn3d(bool on) {
    m_planesIn3d = on;
    if (!on) {
        m_volumeScene->setSlicePlanes({});
        m_view3d->requestRender();
    }
    renderSlices();
}

void MainWindow::setTrajectoryDepth(double mm) {
    m_trajDepth = mm;
    planChanged();
}

void MainWindow::planChanged() {
    showPlan(m_plan.plan());
    const plan::Plan& p = m_plan.plan();
    {
        const QSignalBlocker b(m_trajCombo);
        m_trajCombo->clear();
        for (const plan::Trajectory& t : p.trajectories) m_trajCombo->addItem(QString::fromStdString(t.name));
        m_trajCombo->setCurrentIndex(p.selected);
    }
    if (const plan::Trajectory* cur = p.current()) {
        const QSignalBlocker b(m_radiusSpin);
        m_radiusSpin->setValue(cur->craniotomyRadiusMm);
    }
    m_planLabel->setText(p.trajectories.empty() ? "No trajectory." : QString::fromStdString(plan::describe(p)));
    m_undo->setEnabled(m_plan.canUndo());
    m_redo->setEnabled(m_plan.canRedo());
    m_undo->setText(m_plan.canUndo() ? "&Undo " + QString::fromStdString(m_plan.undoText()) : "&Undo");
    m_redo->setText(m_plan.canRedo() ? "&Redo " + QString::fromStdString(m_plan.redoText()) : "&Redo");
    if (!m_plan.autosaveError().empty()) statusBar()->showMessage("Autosave failed: " + QString::fromStdString(m_plan.autosaveError()));
}

void MainWindow::showPlan(const plan::Plan& p) {
    std::vector<viewer::TrajectoryOverlay> ov;
    std::optional<risk::ClearanceProfile> currentProfile;
    for (std::size_t i = 0; i < p.trajectories.size(); ++i) {
        const plan::Trajectory& t = p.trajectories[i];
        ov.push_back({t.entry, t.target, t.craniotomyRadiusMm, int(i) == p.selected, {}});
        // Red within the margin of a structure at risk; the selected one's profile is also plotted.
        if (!m_risk.empty() && t.complete() && t.lengthMm() > 0) {
            risk::ClearanceProfile prof = risk::clearanceProfile(*t.entry, *t.target, m_risk, risk::kToolRadiusMm);
            ov.back().nearRuns = prof.within(risk::kMarginMm);
            if (int(i) == p.selected) currentProfile = std::move(prof);
        }
    }
    for (auto& sc : m_sliceScenes) sc->setTrajectories(ov);
    renderSlices();
    m_volumeScene->setTrajectories(ov);
    m_view3d->requestRender();
    updateRiskMap(); // follows the entry and the target while it is on
    const plan::Trajectory* cur = p.current();
    if (m_ct && cur && cur->complete() && cur->lengthMm() > 0) {
        const double depth = m_trajDepth < 0 ? 0.5 * cur->lengthMm() : std::min(m_trajDepth, cur->lengthMm());
        m_trajScene->setImage(&*m_ct);
        m_trajScene->setWindow(viewer::kCtWindowPresets[0].level, viewer::kCtWindowPresets[0].width);
        m_trajScene->setPlane(viewer::trajectoryPlane(*cur->entry, *cur->target, depth));
        m_trajScene->setTrajectories(ov);
        const QSize s = m_trajView->deviceSize();
        m_trajScene->update(s.width(), s.height());
        m_trajView->requestRender();
        const QSignalBlocker b(m_trajSlider);
        m_trajSlider->setValue(int(std::lround(1000.0 * depth / cur->lengthMm())));
        m_clearancePlot->setProfile(std::move(currentProfile), risk::kMarginMm, depth,
                                    m_caseFolder.empty() ? "Clearance: open a case with structures at risk"
                                                         : "Clearance: no structures at risk in this case (trephine case risk --case " +
                                                               QString::fromStdString(m_caseFolder) + ")");
    } else {
        m_clearancePlot->setProfile(std::nullopt, risk::kMarginMm, -1.0, "Clearance: no complete trajectory");
        m_trajScene->setImage(nullptr); // nothing to look along
        const QSize s = m_trajView->deviceSize();
        m_trajScene->update(s.width(), s.height());
        m_trajView->requestRender();
    }
}

void MainWindow::selectTrajectory(int index) {
    plan::Plan p = m_plan.plan();
    if (index < 0 || index >= int(p.trajectories.size()) || index == p.selected) return;
    p.selected = index;
    m_plan.apply(p, "select " + p.trajectories[std::size_t(index)].name);
}

void MainWindow::setCraniotomyRadius(double mm) {
    plan::Plan p = m_plan.plan();
    if (!p.current()) return;
    p.current()->craniotomyRadiusMm = mm;
    m_plan.apply(p, "craniotomy radius");
}

void MainWindow::setLayout(Layout l, int pane) {
    m_layout = l;
    std::array<QWidget*, 4> panes{m_sliceViews[0], m_sliceViews[1], m_sliceViews[2], m_view3d};
    for (int i = 0; i < 4; ++i) {
        bool show = true;
        if (l == Layout::Maximised) show = i == pane;
        if (l == Layout::ThreeDPlusSlice) show = i == 3 || i == (pane >= 0 && pane < 3 ? pane : 0);
        panes[std::size_t(i)]->setVisible(show);
    }
}

std::optional<glm::dvec3> MainWindow::pick3d(double x, double y, bool bone) const {
    if (!m_ct) return std::nullopt;
    const auto ray = viewer::viewRay(m_view3d->renderer(), x, y);
    if (!ray) return std::nullopt;
    // March the ray through the CT's box in half-voxel steps; bisect the first crossing.
    const auto [lo, hi] = m_ct->geometry().patientBounds();
    MarchOptions m;
    m.tMax = ray->length;
    for (int k = 0; k < 3; ++k) {
        if (std::abs(ray->dir[k]) < 1e-12) continue;
        double ta = (lo[k] - ray->origin[k]) / ray->dir[k], tb = (hi[k] - ray->origin[k]) / ray->dir[k];
        if (ta > tb) std::swap(ta, tb);
        m.tMin = std::max(m.tMin, ta);
        m.tMax = std::min(m.tMax, tb);
    }
    const glm::dvec3 sp = m_ct->geometry().spacing;
    m.step = 0.5 * std::min({sp.x, sp.y, sp.z});
    m.bisections = 20;
    m.needOutsideFirst = true;
    const auto t = firstCrossing(ray->origin, ray->dir, m, BoneAt{*m_ct, bone ? hu::kBonePick : hu::kSkin});
    if (!t) return std::nullopt;
    return ray->origin + ray->dir * *t;
}

int MainWindow::paneOf(QObject* o) const {
    for (int i = 0; i < 3; ++i)
        if (m_sliceViews[std::size_t(i)] == o) return i;
    return -1;
}

bool MainWindow::eventFilter(QObject* watched, QEvent* event) {
    if (watched == m_view3d && m_ct && event->type() == QEvent::MouseButtonPress && m_placing != Placing::None) {
        // 3D placement: the bone surface along the view ray (Shift: the skin).
        auto* e = static_cast<QMouseEvent*>(event);
        if (e->button() != Qt::LeftButton) return false;
        const double dpr = m_view3d->devicePixelRatioF();
        const auto q = pick3d(e->position().x() * dpr, double(m_view3d->deviceSize().height()) - e->position().y() * dpr,
                              !(e->modifiers() & Qt::ShiftModifier));
        if (!q) {
            statusBar()->showMessage("No skin or bone under the mouse: click on the head");
            return true;
        }
        placeAt(*q);
        setCrosshair(*q);
        return true;
    }
    if (watched == m_view3d && event->type() == QEvent::MouseButtonDblClick) {
        setLayout(m_layout == Layout::FourUp ? Layout::Maximised : Layout::FourUp, 3);
        return true;
    }
    const int pane = paneOf(watched);
    if (pane < 0 || !m_ct) return QMainWindow::eventFilter(watched, event);
    auto* v = m_sliceViews[std::size_t(pane)];
    viewer::SliceScene& sc = *m_sliceScenes[std::size_t(pane)];
    const double dpr = v->devicePixelRatioF();
    auto patientAt = [&](const QPointF& pos) {
        return sc.displayToPatient(pos.x() * dpr, double(v->deviceSize().height()) - pos.y() * dpr);
    };
    switch (event->type()) {
    case QEvent::MouseButtonDblClick:
        setLayout(m_layout == Layout::FourUp ? Layout::Maximised : Layout::FourUp, pane);
        return true;
    case QEvent::MouseButtonPress: {
        auto* e = static_cast<QMouseEvent*>(event);
        if (e->button() == Qt::LeftButton) {
            const glm::dvec3 q = patientAt(e->position());
            if (m_placing != Placing::None) {
                placeAt(q);
                setCrosshair(q);
                return true;
            }
            // Grab a marker of the selected trajectory within 8 device pixels: drag it.
            const Placing grabbed = markerAt(pane, e->position());
            if (grabbed != Placing::None) {
                m_dragPane = pane;
                m_dragPoint = grabbed;
                m_dragPlan = m_plan.plan();
                return true;
            }
            setCrosshair(q);
            return true;
        }
        if (e->button() == Qt::MiddleButton) {
            m_panDrag = true;
            m_panStart = e->position().toPoint();
            return true;
        }
        if (e->button() == Qt::RightButton) { // window/level drag
            m_wlDrag = true;
            m_wlStart = e->position().toPoint();
            const viewer::WindowPreset& w0 = viewer::kCtWindowPresets[0];
            m_wlLevel = m_wlLevel == 0 && m_wlWidth == 0 ? w0.level : m_wlLevel;
            m_wlWidth = m_wlWidth == 0 ? w0.width : m_wlWidth;
            return true;
        }
        break;
    }
    case QEvent::MouseButtonRelease: {
        const Qt::MouseButton b = static_cast<QMouseEvent*>(event)->button();
        if (b == Qt::RightButton) {
            m_wlDrag = false;
            return true;
        }
        if (b == Qt::MiddleButton) {
            m_panDrag = false;
            return true;
        }
        if (b == Qt::LeftButton && m_dragPane >= 0) {
            m_dragPane = -1;
            m_plan.apply(m_dragPlan, m_dragPoint == Placing::Target ? "move target" : "move entry");
            return true;
        }
        break;
    }
    case QEvent::MouseMove: {
        auto* e = static_cast<QMouseEvent*>(event);
        if (m_dragPane == pane) {
            plan::Trajectory* t = m_dragPlan.current();
            if (t) (m_dragPoint == Placing::Target ? t->target : t->entry) = patientAt(e->position());
            showPlan(m_dragPlan); // live, recorded as one edit on release
            return true;
        }
        if (m_panDrag) {
            const glm::dvec3 d = patientAt(e->position()) - patientAt(QPointF(m_panStart));
            m_panStart = e->position().toPoint();
            const SlicePlane pl = sc.plane();
            sc.panBy(-glm::dot(d, pl.u), -glm::dot(d, pl.v));
            const QSize sz = v->deviceSize();
            sc.update(sz.width(), sz.height());
            v->requestRender();
            return true;
        }
        if (m_wlDrag) {
            const QPoint d = e->position().toPoint() - m_wlStart;
            m_wlStart = e->position().toPoint();
            m_wlWidth = std::max(1.0, m_wlWidth + 4.0 * d.x());
            m_wlLevel -= 2.0 * d.y();
            for (auto& s2 : m_sliceScenes) s2->setWindow(m_wlLevel, m_wlWidth);
            renderSlices();
            statusBar()->showMessage(QString("Window/level: L %1 W %2 HU").arg(m_wlLevel, 0, 'f', 0).arg(m_wlWidth, 0, 'f', 0));
            return true;
        }
        m_lastMouse = e->position();
        const glm::dvec3 q = patientAt(e->position());
        const double hu = m_ct->samplePatient(q, std::nan(""));
        statusBar()->showMessage(QString("LPS (%1, %2, %3) mm   RAS (%4, %5, %6) mm   %7")
                                     .arg(q.x, 0, 'f', 1).arg(q.y, 0, 'f', 1).arg(q.z, 0, 'f', 1)
                                     .arg(-q.x, 0, 'f', 1).arg(-q.y, 0, 'f', 1).arg(q.z, 0, 'f', 1)
                                     .arg(std::isnan(hu) ? QString("outside the CT") : QString("%1 HU").arg(hu, 0, 'f', 0)));
        break;
    }
    case QEvent::Wheel:
    case QEvent::KeyPress: {
        if (event->type() == QEvent::Wheel && (static_cast<QWheelEvent*>(event)->modifiers() & Qt::ControlModifier)) {
            sc.setZoom(sc.zoom() * (static_cast<QWheelEvent*>(event)->angleDelta().y() > 0 ? 1.15 : 1.0 / 1.15));
            const QSize sz = v->deviceSize();
            sc.update(sz.width(), sz.height());
            v->requestRender();
            return true;
        }
        if (event->type() == QEvent::KeyPress &&
            (static_cast<QKeyEvent*>(event)->key() == Qt::Key_Delete || static_cast<QKeyEvent*>(event)->key() == Qt::Key_Backspace)) {
            const Placing which = markerAt(pane, m_lastMouse); // the point under the mouse
            if (which != Placing::None) deletePoint(which);
            return true;
        }
        if (event->type() == QEvent::KeyPress && static_cast<QKeyEvent*>(event)->key() == Qt::Key_R) {
            sc.resetView();
            const QSize sz = v->deviceSize();
            sc.update(sz.width(), sz.height());
            v->requestRender();
            return true;
        }
        int steps = 0;
        if (event->type() == QEvent::Wheel) steps = static_cast<QWheelEvent*>(event)->angleDelta().y() > 0 ? 1 : -1;
        else {
            const int k = static_cast<QKeyEvent*>(event)->key();
            steps = k == Qt::Key_Up ? 1 : k == Qt::Key_Down ? -1 : k == Qt::Key_PageUp ? 10 : k == Qt::Key_PageDown ? -10 : 0;
            if (!steps) break;
        }
        // One voxel along the slice normal: the spacing of the index axis closest to it.
        const glm::dvec3 n = sc.plane().normal();
        const ImageGeometry& g = m_ct->geometry();
        int a = 0;
        for (int k = 1; k < 3; ++k)
            if (std::abs(glm::dot(g.direction[k], n)) > std::abs(glm::dot(g.direction[a], n))) a = k;
        sc.setCursor(sc.cursor() + n * (g.spacing[a] * steps));
        const QSize sz = v->deviceSize();
        sc.update(sz.width(), sz.height());
        v->requestRender();
        return true;
    }
    default: break;
    }
    return QMainWindow::eventFilter(watched, event);
}

plan::Bounds MainWindow::planBounds() const {
    plan::Bounds b; // no CT: anything goes
    if (m_ct) {
        const auto [lo, hi] = m_ct->geometry().patientBounds();
        b.lo = lo - glm::dvec3(1.0);
        b.hi = hi + glm::dvec3(1.0);
    }
    return b;
}

bool MainWindow::savePlanAs(const QString& file) {
    try {
        plan::savePlan(m_plan.plan(), file.toStdString());
        statusBar()->showMessage("Plan saved to " + file);
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool MainWindow::openPlan(const QString& file) {
    try {
        const plan::Bounds b = planBounds();
        m_plan.reset(plan::loadPlan(file.toStdString(), b)); // throws before touching the open plan
        statusBar()->showMessage("Plan " + file + " opened");
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool MainWindow::exportMarkups(const QString& file) {
    try {
        plan::exportMarkups(m_plan.plan(), file.toStdString());
        statusBar()->showMessage("3D Slicer markups written to " + file);
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool MainWindow::importMarkups(const QString& file) {
    try {
        const plan::Bounds b = planBounds();
        plan::Plan p = plan::importMarkups(file.toStdString(), b);
        p.caseName = m_caseName.toStdString();
        m_plan.apply(p, "import markups");
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool MainWindow::startSimulation() {
    const plan::Trajectory* t = m_plan.plan().current();
    if (!t || !t->complete()) {
        fail("Start simulation: the selected trajectory needs an entry and a target (Plan ▸ Place target / Place entry).");
        return false;
    }
    m_simTrajectory = *t;
    m_simWidget->setPrelude(std::move(m_pendingPrelude)); // a resumed session's recording, or none
    m_pendingPrelude.reset();
    m_simLabel->setText(QString("Craniotomy for '%1': %2 mm disc around the entry (%3, %4, %5) mm LPS, trajectory %6 mm to the target.")
                            .arg(QString::fromStdString(t->name))
                            .arg(t->craniotomyRadiusMm, 0, 'f', 1)
                            .arg(t->entry->x, 0, 'f', 1).arg(t->entry->y, 0, 'f', 1).arg(t->entry->z, 0, 'f', 1)
                            .arg(t->lengthMm(), 0, 'f', 1));
    setMode(Mode::Simulation);
    try {
        const CraniotomySetup setup = makeCraniotomySetup(*m_ct, m_caseFolder, &*m_simTrajectory, true, m_sliceReconstruction);
        if (const std::string n = setup.reconstructionNote(); !n.empty())
            m_simLabel->setText(m_simLabel->text() + QString("  CT: %1.").arg(QString::fromStdString(n)));
        const std::string report = m_caseFolder.empty() ? std::string()
                                                        : (std::filesystem::path(m_caseFolder) / "session_report.json").string();
        // The recording goes to the case as it happens: a crash loses at most a second of it.
        // (An unfinished session not resumed is set aside first: its recording is kept.)
        if (!m_caseFolder.empty()) {
            if (!m_resuming && findUnfinishedSession(m_caseFolder)) setAsideUnfinishedSession(m_caseFolder);
            m_simWidget->setJournalFolder(std::filesystem::path(beginSessionRecord(m_caseFolder, *m_simTrajectory, m_simWidget->burr()))
                                              .parent_path()
                                              .string());
        }
        if (m_quality) m_simWidget->quality()->follow(*m_quality);
        m_simWidget->start(setup, report);
        m_simWidget->view()->setFocus();
    } catch (const std::exception& e) {
        fail(QString("Start simulation: %1").arg(e.what()));
        return false;
    }
    return true;
}

void MainWindow::offerUnfinishedSession() {
    const UnfinishedSession& u = *m_unfinished;
    if (!u.problem.empty()) {
        statusBar()->showMessage(QString("An unfinished session was found but cannot be resumed: %1 (it is kept in %2)")
                                     .arg(QString::fromStdString(u.problem), QString::fromStdString(u.folder)));
        return;
    }
    if (m_unfinishedAnswer == UnfinishedAnswer::Resume) {
        resumeUnfinishedSession();
        return;
    }
    if (m_unfinishedAnswer == UnfinishedAnswer::SetAside) {
        const std::string kept = setAsideUnfinishedSession(m_caseFolder);
        m_unfinished.reset();
        statusBar()->showMessage("The unfinished session's recording was kept as " + QString::fromStdString(kept));
        return;
    }
    // Not modal: the planning window stays usable while the question waits.
    auto* box = new QMessageBox(QMessageBox::Question, "Trephine — unfinished session",
                                "A simulation session on this case did not end (the application stopped while it ran):\n" +
                                    QString::fromStdString(u.describe()) +
                                    ".\n\nReplay it to where it stopped and go on from there? (No keeps its recording beside the case.)",
                                QMessageBox::Yes | QMessageBox::No, this);
    box->setObjectName("unfinishedSessionDialog");
    box->setAttribute(Qt::WA_DeleteOnClose);
    box->setModal(false);
    connect(box, &QMessageBox::finished, this, [this](int result) {
        if (!m_unfinished) return;
        if (result == QMessageBox::Yes) resumeUnfinishedSession();
        else {
            const std::string kept = setAsideUnfinishedSession(m_caseFolder);
            m_unfinished.reset();
            statusBar()->showMessage("The unfinished session's recording was kept as " + QString::fromStdString(kept));
        }
    });
    box->show();
}

bool MainWindow::resumeUnfinishedSession() {
    if (!m_unfinished || !m_unfinished->problem.empty() || !m_ct) {
        fail("Resume: there is no unfinished session to go on from" +
             (m_unfinished ? QString(": ") + QString::fromStdString(m_unfinished->problem) : QString()) + ".");
        return false;
    }
    const UnfinishedSession u = *m_unfinished;
    m_unfinished.reset();
    // Its plan trajectory, selected (added to the plan when the plan no longer has it).
    plan::Plan p = m_plan.plan();
    int index = -1;
    for (std::size_t i = 0; i < p.trajectories.size(); ++i)
        if (p.trajectories[i].entry == u.trajectory.entry && p.trajectories[i].target == u.trajectory.target) index = int(i);
    if (index < 0) {
        p.trajectories.push_back(u.trajectory);
        index = int(p.trajectories.size()) - 1;
    }
    if (p.selected != index) {
        p.selected = index;
        m_plan.apply(p, "resume the unfinished session");
    }
    m_simWidget->setBurr(u.burr);
    m_resuming = true;
    m_pendingPrelude = u.recording; // startSimulation hands it to the session as its prelude
    const bool ok = startSimulation();
    m_resuming = false;
    if (ok) {
        char b[200];
        std::snprintf(b, sizeof b, "Resumed the unfinished session: replayed to %.1f s%s; go on from there.", u.end.endsAtS,
                      u.end.truncated ? " (its last line was cut short)" : "");
        statusBar()->showMessage(b);
        m_resumedAt = u.end.endsAtS;
    }
    return ok;
}

void MainWindow::applyStyles(bool on) {
    const stylefx::StyleLibrary& lib = m_designer->library();
    try {
        if (on) {
            const tetray::PackedStyles ct = stylefx::pack(lib, lib.ct); // throws for a library without CT styles
            m_volumeScene->setStyles(&ct);
        } else {
            m_volumeScene->setStyles(nullptr);
        }
    } catch (const std::exception& e) {
        const QSignalBlocker block(m_stylesAction);
        m_stylesAction->setChecked(false);
        m_volumeScene->setStyles(nullptr);
        statusBar()->showMessage(QString("Styles are off: %1").arg(e.what()));
        on = false;
    }
    if (m_simWidget) m_simWidget->setStyles(on ? std::optional<stylefx::StyleLibrary>(lib) : std::nullopt);
    if (m_brainLayer) {
        try {
            if (on && !lib.mri.ranges.empty()) {
                const tetray::PackedStyles mri = stylefx::pack(lib, lib.mri);
                m_brainLayer->setStyles(&mri);
            } else {
                m_brainLayer->setStyles(nullptr);
            }
        } catch (const std::exception& e) {
            statusBar()->showMessage(QString("Brain styles are off: %1").arg(e.what()));
        }
    }
    if (on) statusBar()->showMessage(QString("Styles on: %1 styles under one light (edit them in the style designer)").arg(lib.styles.size()));
    m_view3d->requestRender();
}

bool MainWindow::showBrainVolume(bool on, bool isosurface) {
    try {
        if (!on) {
            if (m_brainLayer) m_brainLayer->detach();
            m_brainLayer.reset();
            m_volumeScene->removeCut();
            if (m_ct) showCt();
            return true;
        }
        if (!m_ct || m_caseFolder.empty()) throw Error("open a case with a brain model first (File → Open case…)");
        const std::string meshPath = PatientCase::open(m_caseFolder).brainMeshPath(); // throws naming what to run
        if (!m_mri) throw Error(m_caseFolder + ": the case has no MRI");
        if (!m_brainLayer) {
            const TetMesh mesh = brain::readVtu(meshPath);
            auto layer = std::make_unique<viewer::BrainLayer>();
            layer->setBrain(mesh, *m_mri);
            const double cut = m_ct->geometry().centre().x;
            layer->setOccluder(*m_ct, 250.0f, cut);
            m_volumeScene->cutAwayBelowX(cut);
            // Look from the cut side (the patient's right, −x), a little from above and in front.
            vtkCamera* cam = m_view3d->renderer()->GetActiveCamera();
            const glm::dvec3 c = m_ct->geometry().centre();
            cam->SetFocalPoint(c.x, c.y, c.z);
            cam->SetPosition(c.x - 420, c.y - 200, c.z + 150);
            cam->SetViewUp(0, 0, 1);
            m_view3d->renderer()->ResetCameraClippingRange();
            layer->attach(m_view3d->renderer());
            m_brainLayer = std::move(layer);
            if (m_stylesAction && m_stylesAction->isChecked()) applyStyles(true);
        }
        m_brainLayer->params().mode = isosurface ? tetray::Mode::Isosurface : tetray::Mode::Fvr;
        if (m_brainAction && !m_brainAction->isChecked()) {
            const QSignalBlocker block(m_brainAction);
            m_brainAction->setChecked(true);
        }
        m_view3d->requestRender();
        statusBar()->showMessage(QString("Brain drawn by the tetrahedral ray caster (%1 backend)").arg(m_brainLayer->backendName()));
        return true;
    } catch (const std::exception& e) {
        if (m_brainAction) {
            const QSignalBlocker block(m_brainAction);
            m_brainAction->setChecked(false);
        }
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool MainWindow::openCt(const QString& file) {
    try {
        LoadedImage li = readImage(file.toStdString());
        li.image.setModality(Modality::CT);
        m_ct = std::move(li.image);
        m_caseName = QFileInfo(file).fileName();
        if (m_brainLayer) showBrainVolume(false);
        m_caseFolder.clear();
        m_risk.clear();
        showCt();
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool MainWindow::openMri(const QString& file) {
    try {
        LoadedImage li = readImage(file.toStdString());
        li.image.setModality(Modality::MR);
        m_mri = std::move(li.image);
        showSlices(&*m_mri, false); // the slices show the MRI; the 3D pane keeps the CT
        statusBar()->showMessage("MRI " + QFileInfo(file).fileName() + " shown in the slice panes");
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool MainWindow::saveScreenshot(const QString& file) {
    try {
        const QImage img = grab().toImage();
        writeAtomically(file.toStdString(), [&](const std::string& tmp) {
            if (!img.save(QString::fromStdString(tmp), "PNG")) throw Error(file.toStdString() + ": cannot write the PNG");
        });
        statusBar()->showMessage("Screenshot saved to " + file);
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

} // namespace trephine::app

namespace trephine::app {

bool MainWindow::recordFinishedSession() {
    session::SimulationSession* ses = m_simWidget->session();
    if (!ses || m_caseFolder.empty()) return false;
    const drill::Trajectory& rec = ses->recording();
    if (rec.samples.size() < 2) {
        statusBar()->showMessage("Session finished: too short for a report (under two samples recorded)");
        return false;
    }
    QProgressDialog progress("Building the session report: replaying the session…", QString(), 0, 100, this);
    progress.setObjectName("reportProgress");
    progress.setWindowTitle("Session report");
    progress.setWindowModality(Qt::WindowModal);
    progress.setMinimumDuration(0);
    progress.setValue(0);
    TrainingReportOptions o;
    o.session = ses->options();
    o.live = ses->report(); // the brain touch as the session measured it (no FEM in the replay)
    o.progress = [&progress](double f, const std::string& what) {
        progress.setValue(int(f * 100));
        progress.setLabelText(QString("Building the session report: %1…").arg(QString::fromStdString(what)));
        QCoreApplication::processEvents(QEventLoop::ExcludeUserInputEvents);
    };
    try {
        const RecordedSession r = recordSession(m_caseFolder, ses->setup(), rec, ses->report().toJson(), m_simWidget->startedAt(),
                                                m_simTrajectory ? m_simTrajectory->name : std::string(), o);
        progress.setValue(100);
        m_lastReportPath = QString::fromStdString(r.htmlPath);
        statusBar()->showMessage(QString("Session finished: %1; the report is %2")
                                     .arg(r.report.card.overall ? QString("score %1 / 100").arg(*r.report.card.overall, 0, 'f', 0)
                                                                : QString("not scored (the case has no reference)"),
                                          m_lastReportPath));
        openReport(m_lastReportPath);
        return true;
    } catch (const std::exception& e) {
        fail(QString("The session's report could not be built: %1 (its recording and report are kept in the case folder)").arg(e.what()));
        return false;
    }
}

ReportDialog* MainWindow::openReport(const QString& htmlPath) {
    auto* d = new ReportDialog(htmlPath, this);
    d->setAttribute(Qt::WA_DeleteOnClose);
    d->show();
    d->raise();
    return d;
}

ReportDialog* MainWindow::chooseReport() {
    if (m_caseFolder.empty()) {
        fail("Reports: open a case first (File ▸ Open case…)");
        return nullptr;
    }
    QStringList items, paths;
    const auto h = training::listHistory(m_caseFolder);
    for (auto it = h.rbegin(); it != h.rend(); ++it) {
        const std::string html = (std::filesystem::path(it->folder) / "report.html").string();
        if (it->state != training::HistoryEntry::State::Complete || !std::filesystem::exists(html)) continue;
        items << QString("%1 – %2").arg(QString::fromStdString(it->started), QString::fromStdString(it->trajectoryName));
        paths << QString::fromStdString(html);
    }
    if (items.isEmpty()) {
        fail("Reports: the case has no finished session yet (Plan ▸ Start simulation, then End)");
        return nullptr;
    }
    bool ok = false;
    const QString pick = QInputDialog::getItem(this, "Session reports", "Session (newest first):", items, 0, false, &ok);
    if (!ok) return nullptr;
    return openReport(paths[items.indexOf(pick)]);
}

HistoryDialog* MainWindow::openHistory() {
    if (m_caseFolder.empty()) {
        fail("History: open a case first (File ▸ Open case…)");
        return nullptr;
    }
    auto* d = new HistoryDialog(m_caseFolder, this);
    d->setAttribute(Qt::WA_DeleteOnClose);
    d->show();
    d->raise();
    return d;
}

} // namespace trephine::app
