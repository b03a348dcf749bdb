// SPDX-License-Identifier: GPL-2.0-or-later
#include "stylefx/ui/designer_widget.h"

#include <QCheckBox>
#include <QColorDialog>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QMessageBox>
#include <QMouseEvent>
#include <QPainter>
#include <QPushButton>
#include <QSlider>
#include <QTableWidget>
#include <QRegularExpression>
#include <QTimer>
#include <QVBoxLayout>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "stylefx/io/library_io.h"
#include "stylefx/render/style_preview.h"
#include "stylefx/render/styled_render.h"

namespace trephine::stylefx {
namespace {

constexpr int kIcon = 64, kBig = 256, kPreview = 256;
constexpr int kHistogramWidth = 420;
constexpr float kHistogramLo = -1000.0f, kHistogramHi = 2000.0f; // HU across the histogram

QSlider* slider(int lo, int hi) {
    auto* s = new QSlider(Qt::Horizontal);
    s->setRange(lo, hi);
    return s;
}

QColor toQColor(const glm::vec3& c) { return QColor::fromRgbF(c.x, c.y, c.z); }
glm::vec3 fromQColor(const QColor& c) { return {float(c.redF()), float(c.greenF()), float(c.blueF())}; }

void paintButton(QPushButton* b, const glm::vec3& c) {
    b->setStyleSheet(QString("background-color: %1").arg(toQColor(c).name()));
}

} // namespace

DesignerWidget::DesignerWidget(QWidget* parent) : QWidget(parent) {
    auto* top = new QHBoxLayout(this);
    // Library panel: every style as a small live sphere.
    auto* left = new QVBoxLayout;
    m_list = new QListWidget;
    m_list->setObjectName("styleLibrary");
    m_list->setIconSize(QSize(kIcon, kIcon));
    m_list->setMinimumWidth(190);
    connect(m_list, &QListWidget::currentRowChanged, this, [this](int r) {
        if (!m_updating) select(r);
    });
    left->addWidget(new QLabel("<b>Library</b> (one light for all styles)"));
    left->addWidget(m_list, 1);
    auto* rowA = new QHBoxLayout;
    for (const auto& [text, fn] : std::initializer_list<std::pair<const char*, void (DesignerWidget::*)()>>{
             {"Add", &DesignerWidget::addStyle}, {"Duplicate", &DesignerWidget::duplicateStyle}, {"Delete", &DesignerWidget::deleteStyle}}) {
        auto* b = new QPushButton(text);
        connect(b, &QPushButton::clicked, this, fn);
        rowA->addWidget(b);
    }
    left->addLayout(rowA);
    auto* rowB = new QHBoxLayout;
    auto* openB = new QPushButton("Open…");
    connect(openB, &QPushButton::clicked, this, [this] {
        if (!maybeSave()) return;
        const QString f = QFileDialog::getOpenFileName(this, "Open style library", {}, "Style libraries (*.json)");
        if (!f.isEmpty()) open(f);
    });
    auto* saveB = new QPushButton("Save as…");
    connect(saveB, &QPushButton::clicked, this, [this] {
        const QString f = QFileDialog::getSaveFileName(this, "Save style library", m_path.isEmpty() ? "styles.json" : m_path, "Style libraries (*.json)");
        if (!f.isEmpty()) saveAs(f);
    });
    auto* exportB = new QPushButton("Export PNGs…");
    connect(exportB, &QPushButton::clicked, this, [this] {
        const QString d = QFileDialog::getExistingDirectory(this, "Export sphere maps (MatCaps)");
        if (!d.isEmpty()) exportSphereMaps(d);
    });
    rowB->addWidget(openB);
    rowB->addWidget(saveB);
    rowB->addWidget(exportB);
    left->addLayout(rowB);
    auto* rowC = new QHBoxLayout;
    auto* undoB = new QPushButton("Undo");
    auto* redoB = new QPushButton("Redo");
    connect(undoB, &QPushButton::clicked, this, &DesignerWidget::undo);
    connect(redoB, &QPushButton::clicked, this, &DesignerWidget::redo);
    rowC->addWidget(undoB);
    rowC->addWidget(redoB);
    left->addLayout(rowC);
    top->addLayout(left);

    // The selected style, large: drag on it to move the shared light.
    auto* mid = new QVBoxLayout;
    m_big = new QLabel;
    m_big->setObjectName("selectedStyleSphere");
    m_big->setFixedSize(kBig, kBig);
    m_big->setMouseTracking(false);
    m_big->installEventFilter(this);
    m_big->setToolTip("Click and drag to move the light shared by all styles");
    mid->addWidget(new QLabel("<b>Selected style</b> — drag to move the light"));
    mid->addWidget(m_big);
    m_preview = new QLabel("Open a case for a preview");
    m_preview->setObjectName("stylePreview");
    m_preview->setFixedSize(kPreview, kPreview);
    m_preview->setAlignment(Qt::AlignCenter);
    m_preview->setToolTip("The case's CT drawn by the 3D view's renderer with this library; follows every edit");
    auto* previewB = new QPushButton("Preview the case");
    connect(previewB, &QPushButton::clicked, this, [this] { renderPreview(); });
    m_previewInfo = new QLabel;
    m_previewInfo->setObjectName("stylePreviewInfo");
    mid->addWidget(m_preview);
    mid->addWidget(m_previewInfo);
    mid->addWidget(previewB);
    mid->addStretch(1);
    top->addLayout(mid);

    // Property editors and the style transfer function.
    auto* right = new QVBoxLayout;
    auto* props = new QGroupBox("Material");
    auto* form = new QFormLayout(props);
    m_name = new QLineEdit;
    connect(m_name, &QLineEdit::editingFinished, this, [this] { renameStyle(m_name->text()); });
    form->addRow("Name", m_name);
    m_colour = new QPushButton;
    connect(m_colour, &QPushButton::clicked, this, [this] {
        if (m_selected < 0) return;
        const QColor c = QColorDialog::getColor(toQColor(lib().styles[std::size_t(m_selected)].colour), this, "Base colour");
        if (!c.isValid()) return;
        StyleLibrary n = lib();
        n.styles[std::size_t(m_selected)].colour = fromQColor(c);
        apply(n);
    });
    form->addRow("Colour", m_colour);
    auto* tex = new QPushButton("Import texture…");
    connect(tex, &QPushButton::clicked, this, [this] {
        if (m_selected < 0) return;
        const QString f = QFileDialog::getOpenFileName(this, "Texture (a photo of the material)", {}, "PNG images (*.png)");
        if (f.isEmpty()) return;
        try {
            StyleLibrary n = lib();
            n.styles[std::size_t(m_selected)].texture = loadTexture(f.toStdString());
            n.styles[std::size_t(m_selected)].texturePath = f.toStdString();
            apply(n);
        } catch (const std::exception& e) {
            fail(QString::fromStdString(e.what()));
        }
    });
    auto* clearTex = new QPushButton("No texture");
    connect(clearTex, &QPushButton::clicked, this, [this] {
        if (m_selected < 0) return;
        StyleLibrary n = lib();
        n.styles[std::size_t(m_selected)].texture = nullptr;
        n.styles[std::size_t(m_selected)].texturePath.clear();
        apply(n);
    });
    auto* texRow = new QHBoxLayout;
    texRow->addWidget(tex);
    texRow->addWidget(clearTex);
    form->addRow("Texture", texRow);
    m_shaded = new QCheckBox("Shaded (lit by the shared light)");
    form->addRow(m_shaded);
    m_ambient = slider(0, 200);
    m_diffuse = slider(0, 200);
    m_specular = slider(0, 200);
    m_specular->setObjectName("styleSpecular");
    m_shininess = slider(1, 200);
    form->addRow("Ambient", m_ambient);
    form->addRow("Diffuse", m_diffuse);
    form->addRow("Specular", m_specular);
    form->addRow("Shininess", m_shininess);
    auto* fx = new QGroupBox("Effects");
    auto* fxf = new QFormLayout(fx);
    m_contour = new QCheckBox("Contour highlighting");
    m_contourColour = new QPushButton;
    connect(m_contourColour, &QPushButton::clicked, this, [this] {
        if (m_selected < 0) return;
        const QColor c = QColorDialog::getColor(toQColor(lib().styles[std::size_t(m_selected)].contour.colour), this, "Contour colour");
        if (!c.isValid()) return;
        StyleLibrary n = lib();
        n.styles[std::size_t(m_selected)].contour.colour = fromQColor(c);
        apply(n);
    });
    m_contourWidth = slider(0, 100);
    m_central = new QCheckBox("Central transparency");
    m_centralAmount = slider(0, 100);
    m_centralSoftness = slider(0, 100);
    fxf->addRow(m_contour);
    fxf->addRow("Contour colour", m_contourColour);
    fxf->addRow("Contour width", m_contourWidth);
    fxf->addRow(m_central);
    fxf->addRow("Amount", m_centralAmount);
    fxf->addRow("Softness", m_centralSoftness);
    // One handler for every slider and check box: read the editors into the selected style. While
    // a slider is held, its moves amend one edit (one undo step per drag) and the views follow
    // live; the release ends the edit.
    auto readEditors = [this](bool live) {
        if (m_updating || m_selected < 0) return;
        StyleLibrary n = lib();
        Style& s = n.styles[std::size_t(m_selected)];
        s.shaded = m_shaded->isChecked();
        s.ambient = float(m_ambient->value()) / 100.0f;
        s.diffuse = float(m_diffuse->value()) / 100.0f;
        s.specular = float(m_specular->value()) / 100.0f;
        s.shininess = float(m_shininess->value());
        s.contour.on = m_contour->isChecked();
        s.contour.width = float(m_contourWidth->value()) / 100.0f;
        s.central.on = m_central->isChecked();
        s.central.amount = float(m_centralAmount->value()) / 100.0f;
        s.central.softness = float(m_centralSoftness->value()) / 100.0f;
        if (live) {
            if (m_doc.amend(n, "change a material")) edited();
        } else {
            m_doc.endAmend();
            apply(n);
        }
    };
    for (QSlider* s : {m_ambient, m_diffuse, m_specular, m_shininess, m_contourWidth, m_centralAmount, m_centralSoftness}) {
        connect(s, &QSlider::sliderPressed, this, [this] {
            m_doc.endAmend();
            m_interacting = true;
        });
        connect(s, &QSlider::sliderReleased, this, [this, readEditors] {
            readEditors(true);
            m_doc.endAmend();
            m_interacting = false;
            schedulePreview(); // at the full sample distance
        });
        connect(s, &QSlider::valueChanged, this, [s, readEditors] { readEditors(s->isSliderDown()); });
    }
    for (QCheckBox* c : {m_shaded, m_contour, m_central}) connect(c, &QCheckBox::toggled, this, [readEditors] { readEditors(false); });
    right->addWidget(props);
    right->addWidget(fx);

    auto* stf = new QGroupBox("Style transfer function (CT, HU) over the histogram");
    auto* stfl = new QVBoxLayout(stf);
    m_histogram = new QLabel;
    m_histogram->setObjectName("styleHistogram");
    m_histogram->setFixedHeight(90);
    m_histogram->setAlignment(Qt::AlignLeft | Qt::AlignTop);
    m_histogram->installEventFilter(this);
    m_histogram->setToolTip("Drag a range's edge to move it, or its middle to shift it (HU)");
    stfl->addWidget(m_histogram);
    m_ranges = new QTableWidget(0, 5);
    m_ranges->setObjectName("styleRanges");
    m_ranges->setHorizontalHeaderLabels({"style", "from", "to", "opacity", "ramp"});
    m_ranges->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
    connect(m_ranges, &QTableWidget::cellChanged, this, [this](int row, int col) {
        if (m_updating) return;
        StyleLibrary n = lib();
        StyleRange& r = n.ct.ranges[std::size_t(row)];
        const QString t = m_ranges->item(row, col)->text();
        bool ok = true;
        if (col == 0) r.style = t.toStdString();
        else {
            const float v = t.toFloat(&ok);
            if (col == 1) r.lo = v;
            if (col == 2) r.hi = v;
            if (col == 3) r.opacity = v;
            if (col == 4) r.ramp = v;
        }
        try {
            if (!ok) throw Error("'" + t.toStdString() + "' is not a number");
            n.validate("style transfer function");
            apply(n);
        } catch (const std::exception& e) {
            fail(QString::fromStdString(e.what()));
            refresh(); // the library is untouched; show it again
        }
    });
    stfl->addWidget(m_ranges);
    right->addWidget(stf, 1);
    top->addLayout(right, 1);
    setLibrary(defaultLibrary());
}

QImage DesignerWidget::toImage(const SphereMap& m) const {
    QImage img(m.size, m.size, QImage::Format_ARGB32);
    const glm::vec3 bg(0.16f, 0.17f, 0.2f); // shown over the panel's dark grey
    for (int y = 0; y < m.size; ++y)
        for (int x = 0; x < m.size; ++x) {
            const glm::vec4 c = m.at(x, y);
            const glm::vec3 o = glm::clamp(glm::vec3(c) + (1.0f - c.w) * bg, 0.0f, 1.0f);
            img.setPixel(x, y, qRgb(int(o.x * 255.0f + 0.5f), int(o.y * 255.0f + 0.5f), int(o.z * 255.0f + 0.5f)));
        }
    return img;
}

QImage DesignerWidget::iconImage(int i) const { return i >= 0 && i < int(m_icons.size()) ? m_icons[std::size_t(i)] : QImage(); }

void DesignerWidget::setLibrary(const StyleLibrary& lib, const QString& path) {
    m_doc.reset(lib);
    m_path = path;
    m_selected = lib.styles.empty() ? -1 : 0;
    refresh();
}

void DesignerWidget::setPreviewVolume(const Image* ct) {
    m_ct = ct;
    m_gpuPreview.reset(); // built for the new CT at the next preview
    m_gpuUnavailable.clear();
    refresh();
    schedulePreview();
}

void DesignerWidget::schedulePreview() {
    // Coalesced: however many edits arrive meanwhile (a drag's moves), one render per turn of the
    // event loop, of the library as it is then.
    if (!m_ct || m_previewPending) return;
    if (!isVisible()) { // another mode is on screen: render when the designer is shown again
        m_previewStale = true;
        return;
    }
    m_previewStale = false;
    m_previewPending = true;
    QTimer::singleShot(0, this, [this] {
        m_previewPending = false;
        renderPreview();
    });
}

void DesignerWidget::select(int i) {
    m_selected = i >= 0 && i < int(lib().styles.size()) ? i : -1;
    refresh();
}

void DesignerWidget::edited() {
    if (m_selected >= int(lib().styles.size())) m_selected = int(lib().styles.size()) - 1;
    refresh();
    schedulePreview();
    emit libraryChanged();
}

void DesignerWidget::apply(const StyleLibrary& next) {
    if (m_doc.apply(next, "edit")) edited();
}

void DesignerWidget::undo() {
    if (!m_doc.canUndo()) return;
    m_doc.undo();
    edited();
}

void DesignerWidget::redo() {
    if (!m_doc.canRedo()) return;
    m_doc.redo();
    edited();
}

bool DesignerWidget::dragLightTo(const QPoint& pos) {
    const auto n = sphereNormal(pos.x(), pos.y(), kBig);
    if (!n) return false;
    // The light comes from the point dragged to: the normal there points at it. A drag during
    // one press is one edit (the document amends it until the release).
    m_doc.dragLight(*n);
    refresh();
    schedulePreview();
    emit libraryChanged();
    return true;
}

int DesignerWidget::histogramX(float hu) {
    return int(std::lround((hu - kHistogramLo) / (kHistogramHi - kHistogramLo) * float(kHistogramWidth)));
}

bool DesignerWidget::dragRange(const RangeDrag& drag, float hu) {
    if (drag.range < 0 || drag.range >= int(lib().ct.ranges.size())) return false;
    StyleLibrary n = lib();
    std::vector<StyleRange>& rs = n.ct.ranges;
    StyleRange& r = rs[std::size_t(drag.range)];
    // Neighbours bound the range (with their ramps), so the ranges stay ascending and apart.
    const float floorHu = drag.range > 0 ? rs[std::size_t(drag.range - 1)].hi + rs[std::size_t(drag.range - 1)].ramp + r.ramp : -4000.0f;
    const float ceilHu =
        drag.range + 1 < int(rs.size()) ? rs[std::size_t(drag.range + 1)].lo - rs[std::size_t(drag.range + 1)].ramp - r.ramp : 8000.0f;
    constexpr float kMinWidth = 5.0f;
    if (drag.what == RangeDrag::Lo) r.lo = std::clamp(hu, floorHu, r.hi - kMinWidth);
    else if (drag.what == RangeDrag::Hi) r.hi = std::clamp(hu, r.lo + kMinWidth, ceilHu);
    else {
        const float width = r.hi - r.lo;
        r.lo = std::clamp(hu - drag.grab, floorHu, ceilHu - width);
        r.hi = r.lo + width;
    }
    try {
        n.validate("style transfer function");
    } catch (const std::exception&) {
        return false; // a neighbour's ramp leaves no room: the range stays
    }
    if (m_doc.amend(n, "drag a style range")) edited();
    return true;
}

void DesignerWidget::showEvent(QShowEvent* event) {
    QWidget::showEvent(event);
    if (m_previewStale) schedulePreview();
}

bool DesignerWidget::eventFilter(QObject* watched, QEvent* event) {
    if (watched == m_big) {
        if (event->type() == QEvent::MouseButtonPress) {
            m_doc.endAmend(); // a new press is a new edit
            m_interacting = true;
            dragLightTo(static_cast<QMouseEvent*>(event)->position().toPoint());
            return true;
        }
        if (event->type() == QEvent::MouseMove && (static_cast<QMouseEvent*>(event)->buttons() & Qt::LeftButton)) {
            dragLightTo(static_cast<QMouseEvent*>(event)->position().toPoint());
            return true;
        }
        if (event->type() == QEvent::MouseButtonRelease) {
            m_doc.endAmend();
            m_interacting = false;
            if (m_ct) renderPreview();
            return true;
        }
    }
    if (watched == m_histogram) {
        const auto huAt = [](const QPoint& p) {
            return kHistogramLo + (kHistogramHi - kHistogramLo) * float(std::clamp(p.x(), 0, kHistogramWidth)) / float(kHistogramWidth);
        };
        const auto xOf = [](float hu) { return (hu - kHistogramLo) / (kHistogramHi - kHistogramLo) * float(kHistogramWidth); };
        if (event->type() == QEvent::MouseButtonPress) {
            const QPoint p = static_cast<QMouseEvent*>(event)->position().toPoint();
            m_doc.endAmend();
            m_rangeDrag = {};
            // The nearest edge within 5 pixels, else the range under the pointer (shifted whole).
            float best = 5.5f;
            const auto& ranges = lib().ct.ranges;
            for (int i = 0; i < int(ranges.size()); ++i)
                for (int e = 0; e < 2; ++e) {
                    const float d = std::abs(float(p.x()) - xOf(e == 0 ? ranges[std::size_t(i)].lo : ranges[std::size_t(i)].hi));
                    if (d < best) best = d, m_rangeDrag = {i, e == 0 ? RangeDrag::Lo : RangeDrag::Hi, 0.0f};
                }
            if (m_rangeDrag.range < 0)
                for (int i = 0; i < int(ranges.size()); ++i)
                    if (huAt(p) >= ranges[std::size_t(i)].lo && huAt(p) <= ranges[std::size_t(i)].hi)
                        m_rangeDrag = {i, RangeDrag::Both, huAt(p) - ranges[std::size_t(i)].lo};
            m_interacting = m_rangeDrag.range >= 0;
            return true;
        }
        if (event->type() == QEvent::MouseMove && m_rangeDrag.range >= 0 &&
            (static_cast<QMouseEvent*>(event)->buttons() & Qt::LeftButton)) {
            dragRange(m_rangeDrag, std::round(huAt(static_cast<QMouseEvent*>(event)->position().toPoint()) / 5.0f) * 5.0f);
            return true;
        }
        if (event->type() == QEvent::MouseButtonRelease) {
            const bool dragged = m_rangeDrag.range >= 0;
            m_rangeDrag = {};
            m_doc.endAmend();
            m_interacting = false;
            if (dragged) schedulePreview(); // at the full sample distance
            return true;
        }
    }
    return QWidget::eventFilter(watched, event);
}

void DesignerWidget::addStyle() {
    m_selected = m_doc.addStyle();
    edited();
}

void DesignerWidget::duplicateStyle() {
    if (m_selected < 0) return;
    m_selected = m_doc.duplicateStyle(m_selected);
    edited();
}

void DesignerWidget::deleteStyle() {
    if (m_selected < 0) return;
    try {
        m_doc.deleteStyle(m_selected);
        edited();
    } catch (const Error& e) {
        fail(QString::fromStdString(e.what()));
    }
}

void DesignerWidget::renameStyle(const QString& name) {
    if (m_selected < 0 || m_updating) return;
    try {
        m_doc.renameStyle(m_selected, name.trimmed().toStdString());
        edited();
    } catch (const Error& e) {
        fail(QString::fromStdString(e.what()));
        refresh();
    }
}

bool DesignerWidget::open(const QString& path) {
    try {
        setLibrary(loadLibrary(path.toStdString()), path); // the open library stays on error
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool DesignerWidget::saveAs(const QString& path) {
    try {
        saveLibrary(lib(), path.toStdString());
        m_path = path;
        m_doc.markSaved();
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool DesignerWidget::exportSphereMaps(const QString& folder) {
    try {
        for (const Style& s : lib().styles) {
            QString base = QString::fromStdString(s.name);
            base.replace(QRegularExpression("[^A-Za-z0-9-]"), "_");
            writeSphereMapPng(synthesize(s, lib().light, 256), QDir(folder).filePath(base + ".png").toStdString());
        }
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool DesignerWidget::renderPreview() {
    if (!m_ct) return false;
    try {
        viewer::RgbImage img;
        // The GPU path (the 3D view's renderer, off screen) where this machine has OpenGL; else
        // the CPU reference, said under the preview.
        if (!m_gpuPreview && m_gpuUnavailable.isEmpty()) {
            try {
                m_gpuPreview = std::make_unique<StylePreview>(*m_ct, kPreview);
            } catch (const std::exception& e) {
                m_gpuUnavailable = QString::fromStdString(e.what());
            }
        }
        if (m_gpuPreview) {
            img = m_gpuPreview->render(lib(), m_interacting);
            m_previewMs = m_gpuPreview->lastMs();
            m_previewPath = "GPU";
        } else {
            const auto t0 = std::chrono::steady_clock::now();
            StyledRenderOptions o;
            o.width = o.height = kPreview;
            img = renderStyledCt(*m_ct, lib(), o);
            m_previewMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            m_previewPath = "CPU";
        }
        m_previewImage = QImage(img.rgb.data(), img.width, img.height, img.width * 3, QImage::Format_RGB888).copy();
        m_preview->setPixmap(QPixmap::fromImage(m_previewImage));
        ++m_previewCount;
        m_previewInfo->setText(m_previewPath == "GPU" ? QString("3D view's renderer: %1 ms").arg(m_previewMs, 0, 'f', 0)
                                                      : QString("CPU reference (%1): %2 ms").arg(m_gpuUnavailable).arg(m_previewMs, 0, 'f', 0));
        return true;
    } catch (const std::exception& e) {
        fail(QString::fromStdString(e.what()));
        return false;
    }
}

bool DesignerWidget::maybeSave() {
    if (!m_doc.modified()) return true;
    const auto r = QMessageBox::question(this, "Style designer", "The style library has unsaved changes. Save them?",
                                         QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel);
    if (r == QMessageBox::Cancel) return false;
    if (r == QMessageBox::Save) {
        const QString f = m_path.isEmpty() ? QFileDialog::getSaveFileName(this, "Save style library", "styles.json", "Style libraries (*.json)") : m_path;
        return !f.isEmpty() && saveAs(f);
    }
    return true;
}

void DesignerWidget::fail(const QString& message) {
    m_lastError = message;
    auto* box = new QMessageBox(QMessageBox::Warning, "Style designer", message, QMessageBox::Ok, this);
    box->setObjectName("styleError");
    box->setAttribute(Qt::WA_DeleteOnClose);
    box->open();
}

void DesignerWidget::refresh() {
    m_updating = true;
    // Every sphere re-synthesised under the shared light (10 styles at 128²: ~10 ms).
    m_icons.clear();
    m_list->clear();
    for (const Style& s : lib().styles) {
        m_icons.push_back(toImage(synthesize(s, lib().light, 128)).scaled(kIcon, kIcon, Qt::IgnoreAspectRatio, Qt::SmoothTransformation));
        m_list->addItem(new QListWidgetItem(QIcon(QPixmap::fromImage(m_icons.back())), QString::fromStdString(s.name)));
    }
    m_list->setCurrentRow(m_selected);
    if (m_selected >= 0) m_big->setPixmap(QPixmap::fromImage(toImage(synthesize(lib().styles[std::size_t(m_selected)], lib().light, kBig))));
    else m_big->clear();
    refreshEditors();
    m_updating = false;
}

void DesignerWidget::refreshEditors() {
    const bool have = m_selected >= 0;
    for (QWidget* w : std::initializer_list<QWidget*>{m_name, m_colour, m_shaded, m_ambient, m_diffuse, m_specular, m_shininess, m_contour,
                                                      m_contourColour, m_contourWidth, m_central, m_centralAmount, m_centralSoftness})
        w->setEnabled(have);
    if (have) {
        const Style& s = lib().styles[std::size_t(m_selected)];
        m_name->setText(QString::fromStdString(s.name));
        paintButton(m_colour, s.colour);
        paintButton(m_contourColour, s.contour.colour);
        m_shaded->setChecked(s.shaded);
        m_ambient->setValue(int(std::lround(s.ambient * 100)));
        m_diffuse->setValue(int(std::lround(s.diffuse * 100)));
        m_specular->setValue(int(std::lround(s.specular * 100)));
        m_shininess->setValue(int(std::lround(s.shininess)));
        m_contour->setChecked(s.contour.on);
        m_contourWidth->setValue(int(std::lround(s.contour.width * 100)));
        m_central->setChecked(s.central.on);
        m_centralAmount->setValue(int(std::lround(s.central.amount * 100)));
        m_centralSoftness->setValue(int(std::lround(s.central.softness * 100)));
    }
    m_ranges->setRowCount(int(lib().ct.ranges.size()));
    for (int r = 0; r < int(lib().ct.ranges.size()); ++r) {
        const StyleRange& x = lib().ct.ranges[std::size_t(r)];
        const QStringList cells{QString::fromStdString(x.style), QString::number(x.lo), QString::number(x.hi), QString::number(x.opacity),
                                QString::number(x.ramp)};
        for (int c = 0; c < 5; ++c) m_ranges->setItem(r, c, new QTableWidgetItem(cells[c]));
    }
    // The CT histogram (log counts, −1000…2000 HU) with each range as a band of its style's colour.
    const int W = kHistogramWidth, H = 90;
    QImage hist(W, H, QImage::Format_RGB32);
    hist.fill(QColor(30, 32, 38));
    QPainter p(&hist);
    const float lo = kHistogramLo, hi = kHistogramHi;
    for (const StyleRange& x : lib().ct.ranges) {
        const int i = lib().indexOf(x.style);
        if (i < 0) continue;
        const int x0 = int((x.lo - lo) / (hi - lo) * W), x1 = int((x.hi - lo) / (hi - lo) * W);
        QColor c = toQColor(lib().styles[std::size_t(i)].colour);
        c.setAlphaF(0.25 + 0.6 * x.opacity);
        p.fillRect(QRect(x0, 0, std::max(1, x1 - x0), H), c);
    }
    if (m_ct) {
        std::vector<double> bins(W, 0.0);
        std::visit(
            [&](const auto& v) {
                for (std::size_t k = 0; k < v.size(); k += 7) {
                    const int b = int((float(v[k]) - lo) / (hi - lo) * W);
                    if (b >= 0 && b < W) bins[std::size_t(b)] += 1.0;
                }
            },
            m_ct->buffer());
        double top = 1.0;
        for (double b : bins) top = std::max(top, std::log1p(b));
        p.setPen(QColor(220, 220, 220));
        for (int b = 0; b < W; ++b) p.drawLine(b, H - 1, b, H - 1 - int(std::log1p(bins[std::size_t(b)]) / top * (H - 4)));
    }
    p.end();
    m_histogram->setPixmap(QPixmap::fromImage(hist));
}

} // namespace trephine::stylefx
