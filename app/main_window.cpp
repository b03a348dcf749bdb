// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/main_window.h"

#include <QAction>
#include <QActionGroup>
#include <QApplication>
#include <QFileDialog>
#include <QFileInfo>
#include <QGridLayout>
#include <QLabel>
#include <QMenuBar>
#include <QMessageBox>
#include <QStackedWidget>
#include <QStatusBar>
#include <QSignalBlocker>
#include <QToolBar>

#include <filesystem>

#include <vtkGenericRenderWindowInteractor.h>
#include <vtkCamera.h>
#include <vtkInteractorStyleUser.h>
#include <vtkRenderer.h>

#include "planning/brain/surface.h"
#include "planning/case/patient_case.h"
#include "simulation/common/atomic_file.h"
#include "viewer/core/brain_layer.h"
#include "viewer/core/scenes.h"
#include "viewer/qt/vtk_view_widget.h"

namespace trephine::app {

namespace {
constexpr std::array<SliceOrientation, 3> kOrientations{SliceOrientation::Axial, SliceOrientation::Sagittal,
                                                          SliceOrientation::Coronal};

QWidget* comingPage(const QString& title, const QString& text) {
    auto* w = new QWidget;
    auto* l = new QVBoxLayout(w);
    auto* t = new QLabel("<h2>" + title + "</h2><p>" + text + "</p>");
    t->setWordWrap(true);
    t->setAlignment(Qt::AlignCenter);
    l->addWidget(t);
    return w;
}
} // namespace

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
    setWindowTitle("Trephine");
    resize(1280, 860);
    m_stack = new QStackedWidget(this);
    m_stack->addWidget(buildPlanningPage());
    m_stack->addWidget(comingPage(
        "Simulation",
        "The craniotomy trainer: drill the patient's skull with a 6-DoF device, then touch the brain. "
        "Open a case and plan an entry point first; drilling arrives with the simulation issues."));
    m_stack->addWidget(comingPage("Style designer",
                                  "Lit-sphere styles for skin, bone, brain and tools sharing one light. "
                                  "The designer arrives with the style-designer issue."));
    setCentralWidget(m_stack);
    buildMenus();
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
        grid->addWidget(v, cells[i].first, cells[i].second);
    }
    grid->addWidget(m_view3d, 0, 1);
    return page;
}

void MainWindow::setMode(Mode m) {
    m_stack->setCurrentIndex(int(m));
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

void MainWindow::showCt() {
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
        m_ct = std::move(ct);
        m_mri = std::move(mri);
        m_caseName = QString::fromStdString(c.name());
        if (m_brainLayer) showBrainVolume(false);
        m_caseFolder = c.folder();
        showCt();
        setWindowTitle("Trephine — " + m_caseName);
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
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
        const std::filesystem::path f(m_caseFolder);
        if (!std::filesystem::exists(f / "brain.vtu"))
            throw Error(m_caseFolder + ": the case has no brain model (run 'trephine case register --case " + m_caseFolder + "')");
        if (!m_mri) throw Error(m_caseFolder + ": the case has no MRI");
        if (!m_brainLayer) {
            const TetMesh mesh = brain::readVtu((f / "brain.vtu").string());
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
