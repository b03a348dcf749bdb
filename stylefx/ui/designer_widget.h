// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The style designer (reference Fig. 3.19–3.20): the library as small live spheres, the selected
/// style as a large sphere whose click-drag moves the light all styles share, property editors,
/// the style transfer function over the CT's histogram, a preview of the case rendered with the
/// library, undo/redo and files. The widget only edits a StyleLibrary (plain data); synthesis and
/// rendering are stylefx's core and render layers.
#include <QImage>
#include <QWidget>

#include <memory>
#include <vector>

#include "simulation/image/image.h"
#include "stylefx/core/library_document.h"
#include "stylefx/core/style.h"
#include "stylefx/render/style_preview.h"

class QListWidget;
class QLabel;
class QLineEdit;
class QSlider;
class QCheckBox;
class QPushButton;
class QTableWidget;

namespace trephine::stylefx {

class DesignerWidget : public QWidget {
    Q_OBJECT
  public:
    explicit DesignerWidget(QWidget* parent = nullptr);

    const StyleLibrary& library() const { return m_doc.library(); }
    /// The library with its history and rules (what the widget edits).
    LibraryDocument& document() { return m_doc; }
    /// Replaces the library (opening a file): clears the history, marks it unmodified.
    void setLibrary(const StyleLibrary& lib, const QString& path = {});
    /// The CT the preview renders and whose histogram the transfer editor shows (not owned).
    void setPreviewVolume(const Image* ct);
    int selected() const { return m_selected; }
    void select(int index);
    /// Every edit: records the previous library for undo, marks modified, refreshes the views.
    void apply(const StyleLibrary& next);
    void undo();
    void redo();
    bool isModified() const { return m_doc.modified(); }
    /// Moves the shared light to the point of the large sphere under `pos` (widget coordinates
    /// of the large sphere label); false outside the sphere.
    bool dragLightTo(const QPoint& pos);
    void addStyle();
    void duplicateStyle();
    void deleteStyle();
    void renameStyle(const QString& name);
    bool open(const QString& path);
    bool saveAs(const QString& path);
    bool exportSphereMaps(const QString& folder);
    /// Renders the preview now (the CT with the library, through the GPU path where there is
    /// OpenGL, else the CPU reference); returns false without a CT. Every edit (a light drag's
    /// moves, a held slider) schedules one, coalesced to one per turn of the event loop; while
    /// the designer is hidden (another mode on screen) none renders until it is shown again.
    bool renderPreview();
    /// The preview's last render: wall ms, the path ("GPU" or "CPU"), renders so far.
    double lastPreviewMs() const { return m_previewMs; }
    QString previewPath() const { return m_previewPath; }
    int previewCount() const { return m_previewCount; }
    /// Asks to save unsaved changes; false when the user cancels.
    bool maybeSave();

    /// A drag on the histogram: a range's lower or upper edge, or the whole range (grabbed
    /// `grab` HU above its lower edge). dragRange moves it to `hu`, bounded by its neighbours
    /// (ramps included); a drag's moves amend one edit. False when nothing moved.
    struct RangeDrag {
        int range = -1;
        enum What { Lo, Hi, Both } what = Lo;
        float grab = 0.0f;
    };
    bool dragRange(const RangeDrag& drag, float hu);
    QLabel* histogram() const { return m_histogram; }
    /// The histogram's x (label pixels) of a value in HU.
    static int histogramX(float hu);

    QLabel* bigSphere() const { return m_big; }
    QListWidget* styleList() const { return m_list; }
    const QImage& previewImage() const { return m_previewImage; }
    QImage iconImage(int index) const;
    QString lastError() const { return m_lastError; }

  signals:
    void libraryChanged();

  protected:
    bool eventFilter(QObject* watched, QEvent* event) override;
    void showEvent(QShowEvent* event) override; ///< renders a preview that went stale while hidden

  private:
    void refresh();
    void refreshEditors();
    void schedulePreview();
    void fail(const QString& message);
    QImage toImage(const SphereMap& m) const;

    const StyleLibrary& lib() const { return m_doc.library(); }
    void edited(); ///< after any change of the document: selection in range, views, signal
    LibraryDocument m_doc;
    QString m_path, m_lastError;
    bool m_updating = false;
    int m_selected = -1;
    const Image* m_ct = nullptr;
    std::vector<QImage> m_icons;
    QImage m_previewImage;
    std::unique_ptr<StylePreview> m_gpuPreview;
    QString m_gpuUnavailable, m_previewPath;
    bool m_previewPending = false;
    bool m_previewStale = false; ///< edits arrived while the designer was hidden
    RangeDrag m_rangeDrag;
    bool m_interacting = false; ///< a light drag or a held slider: the preview's interactive frames
    double m_previewMs = 0.0;
    int m_previewCount = 0;

    QListWidget* m_list = nullptr;
    QLabel *m_big = nullptr, *m_preview = nullptr, *m_previewInfo = nullptr, *m_histogram = nullptr;
    QLineEdit* m_name = nullptr;
    QPushButton *m_colour = nullptr, *m_contourColour = nullptr;
    QSlider *m_ambient = nullptr, *m_diffuse = nullptr, *m_specular = nullptr, *m_shininess = nullptr;
    QSlider *m_contourWidth = nullptr, *m_centralAmount = nullptr, *m_centralSoftness = nullptr;
    QCheckBox *m_shaded = nullptr, *m_contour = nullptr, *m_central = nullptr;
    QTableWidget* m_ranges = nullptr;
};

} // namespace trephine::stylefx
