// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// A Qt6 widget hosting a VTK render window, written for Qt6 because Debian builds VTK's own Qt
/// module for Qt5. QOpenGLWidget owns the OpenGL context; VTK renders with a
/// vtkGenericOpenGLRenderWindow into its own framebuffer, which paintGL blits into the widget's.
/// Mouse, wheel, key, enter/leave, resize and device-pixel-ratio changes are forwarded to a
/// vtkGenericRenderWindowInteractor, so VTK's interactor styles work unchanged.
#include <QOpenGLWidget>

#include <vtkSmartPointer.h>

class vtkGenericOpenGLRenderWindow;
class vtkGenericRenderWindowInteractor;
class vtkRenderer;
class vtkObject;

namespace trephine::viewer {

class VtkViewWidget : public QOpenGLWidget {
    Q_OBJECT
  public:
    explicit VtkViewWidget(QWidget* parent = nullptr);
    ~VtkViewWidget() override;

    vtkGenericOpenGLRenderWindow* renderWindow() const;
    vtkGenericRenderWindowInteractor* interactor() const;
    /// The widget's one renderer (full viewport).
    vtkRenderer* renderer() const;
    /// Asks for a VTK render at the next paint.
    void requestRender();
    /// Size of the render window in device pixels.
    QSize deviceSize() const;
    /// Number of VTK renders done so far (for tests and diagnostics).
    int renderCount() const { return m_renderCount; }
    /// Wall time of the last VTK render done in paintGL (ms; 0 before the first).
    double lastRenderMs() const { return m_lastRenderMs; }

  signals:
    /// Emitted when the device-pixel size changes (resize or a screen with another DPR).
    void deviceResized(int width, int height);

  protected:
    void initializeGL() override;
    void paintGL() override;
    void resizeGL(int w, int h) override;
    void mousePressEvent(QMouseEvent* e) override;
    void mouseReleaseEvent(QMouseEvent* e) override;
    void mouseMoveEvent(QMouseEvent* e) override;
    void mouseDoubleClickEvent(QMouseEvent* e) override;
    void wheelEvent(QWheelEvent* e) override;
    void keyPressEvent(QKeyEvent* e) override;
    void keyReleaseEvent(QKeyEvent* e) override;
    void enterEvent(QEnterEvent* e) override;
    void leaveEvent(QEvent* e) override;

  private:
    void onWindowEvent(vtkObject* caller, unsigned long eventId, void* callData);
    void forwardMouse(QMouseEvent* e, unsigned long eventId, int repeat);
    void cleanupContext();

    vtkSmartPointer<vtkGenericOpenGLRenderWindow> m_window;
    vtkSmartPointer<vtkGenericRenderWindowInteractor> m_interactor;
    vtkSmartPointer<vtkRenderer> m_renderer;
    bool m_contextReady = false;
    bool m_inPaint = false;
    bool m_renderPending = true;
    int m_renderCount = 0;
    double m_lastRenderMs = 0;
    QSize m_lastDeviceSize;
};

} // namespace trephine::viewer
