// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/qt/vtk_view_widget.h"

#include <chrono>

#include <QKeyEvent>
#include <QMouseEvent>
#include <QOpenGLContext>
#include <QOpenGLExtraFunctions>
#include <QWheelEvent>

#include <vtkCallbackCommand.h>
#include <vtkCommand.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkGenericRenderWindowInteractor.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkOpenGLFramebufferObject.h>
#include <vtkOpenGLState.h>
#include <vtkRenderer.h>

namespace trephine::viewer {

namespace {
/// VTK keysyms (X11 names) for the keys interactor styles and our views react to.
const char* keySym(int key) {
    switch (key) {
    case Qt::Key_Up: return "Up";
    case Qt::Key_Down: return "Down";
    case Qt::Key_Left: return "Left";
    case Qt::Key_Right: return "Right";
    case Qt::Key_PageUp: return "Prior";
    case Qt::Key_PageDown: return "Next";
    case Qt::Key_Home: return "Home";
    case Qt::Key_End: return "End";
    case Qt::Key_Escape: return "Escape";
    case Qt::Key_Return:
    case Qt::Key_Enter: return "Return";
    case Qt::Key_Space: return "space";
    case Qt::Key_Delete: return "Delete";
    case Qt::Key_Backspace: return "BackSpace";
    case Qt::Key_Tab: return "Tab";
    case Qt::Key_Shift: return "Shift_L";
    case Qt::Key_Control: return "Control_L";
    case Qt::Key_Alt: return "Alt_L";
    case Qt::Key_Plus: return "plus";
    case Qt::Key_Minus: return "minus";
    default: return nullptr;
    }
}
} // namespace

VtkViewWidget::VtkViewWidget(QWidget* parent) : QOpenGLWidget(parent) {
    setFocusPolicy(Qt::StrongFocus);
    setMouseTracking(true);
    setUpdateBehavior(QOpenGLWidget::NoPartialUpdate);
    setMinimumSize(64, 64);

    m_window = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
    // Nothing may render before Qt has made our context (initializeGL).
    m_window->SetReadyForRendering(false);
    // VTK renders into its own framebuffer; paintGL blits it into the widget's framebuffer.
    m_window->SetFrameBlitModeToNoBlit();
    m_window->SetMultiSamples(0);
    m_renderer = vtkSmartPointer<vtkRenderer>::New();
    m_window->AddRenderer(m_renderer);

    m_interactor = vtkSmartPointer<vtkGenericRenderWindowInteractor>::New();
    m_interactor->SetRenderWindow(m_window);
    auto style = vtkSmartPointer<vtkInteractorStyleTrackballCamera>::New();
    m_interactor->SetInteractorStyle(style);
    m_interactor->Initialize();

    auto cb = vtkSmartPointer<vtkCallbackCommand>::New();
    cb->SetClientData(this);
    cb->SetCallback([](vtkObject* caller, unsigned long id, void* client, void* data) {
        static_cast<VtkViewWidget*>(client)->onWindowEvent(caller, id, data);
    });
    for (unsigned long id : {vtkCommand::WindowMakeCurrentEvent, vtkCommand::WindowIsCurrentEvent,
                             vtkCommand::WindowFrameEvent})
        m_window->AddObserver(id, cb);
}

VtkViewWidget::~VtkViewWidget() {
    makeCurrent();
    cleanupContext();
}

vtkGenericOpenGLRenderWindow* VtkViewWidget::renderWindow() const { return m_window; }
vtkGenericRenderWindowInteractor* VtkViewWidget::interactor() const { return m_interactor; }
vtkRenderer* VtkViewWidget::renderer() const { return m_renderer; }

QSize VtkViewWidget::deviceSize() const { return size() * devicePixelRatioF(); }

void VtkViewWidget::requestRender() {
    m_renderPending = true;
    update();
}

void VtkViewWidget::onWindowEvent(vtkObject*, unsigned long id, void* data) {
    switch (id) {
    case vtkCommand::WindowMakeCurrentEvent:
        // The context alone, not QOpenGLWidget::makeCurrent(): that also rebinds the widget's
        // framebuffer behind the back of VTK's cached GL state.
        if (context() && QOpenGLContext::currentContext() != context()) context()->makeCurrent(context()->surface());
        break;
    case vtkCommand::WindowIsCurrentEvent:
        *static_cast<bool*>(data) = context() && QOpenGLContext::currentContext() == context();
        break;
    case vtkCommand::WindowFrameEvent:
        // A render finished (maybe started by the interactor outside paintGL): show it.
        ++m_renderCount;
        if (!m_inPaint) update();
        break;
    default:
        break;
    }
}

void VtkViewWidget::initializeGL() {
    if (!m_window) return;
    connect(context(), &QOpenGLContext::aboutToBeDestroyed, this, &VtkViewWidget::cleanupContext,
            Qt::UniqueConnection);
    vtkOpenGLState* state = m_window->GetState();
    state->Reset();
    state->vtkglDepthFunc(GL_LEQUAL); // Qt leaves GL_LESS; VTK expects GL_LEQUAL
    m_window->SetOwnContext(0);
    m_window->SetReadyForRendering(true);
    m_window->SetForceMaximumHardwareLineWidth(1);
    m_window->OpenGLInitContext();
    m_contextReady = true;
    m_renderPending = true;
    resizeGL(width(), height());
}

void VtkViewWidget::resizeGL(int, int) {
    if (!m_window) return;
    const double dpr = devicePixelRatioF();
    const QSize dev = size() * dpr;
    m_window->SetDPI(int(72 * dpr));
    m_interactor->UpdateSize(dev.width(), dev.height()); // also sizes the render window
    m_renderPending = true;
    if (dev != m_lastDeviceSize) {
        m_lastDeviceSize = dev;
        emit deviceResized(dev.width(), dev.height());
    }
}

void VtkViewWidget::paintGL() {
    if (!m_window || !m_contextReady) return;
    const QSize dev = deviceSize();
    if (dev != m_lastDeviceSize) resizeGL(width(), height()); // DPR changed without a resize
    m_inPaint = true;
    vtkOpenGLState* state = m_window->GetState();
    state->Reset();
    state->Push();
    state->vtkglDepthFunc(GL_LEQUAL);
    if (m_renderPending) {
        m_renderPending = false;
        const auto t0 = std::chrono::steady_clock::now();
        m_interactor->Render();
        m_lastRenderMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    // A render may have switched contexts (other widgets' progress, say): ours again.
    makeCurrent();
    QOpenGLExtraFunctions* f = context()->extraFunctions();
    f->glBindFramebuffer(GL_DRAW_FRAMEBUFFER, defaultFramebufferObject());
    const GLenum buf = GL_COLOR_ATTACHMENT0;
    f->glDrawBuffers(1, &buf);
    const GLboolean scissor = f->glIsEnabled(GL_SCISSOR_TEST);
    if (scissor) {
        state->vtkglDisable(GL_SCISSOR_TEST);
        f->glDisable(GL_SCISSOR_TEST);
    }
    int* src = m_window->GetRenderFramebuffer()->GetLastSize();
    m_window->BlitDisplayFramebuffer(0, 0, 0, src[0], src[1], 0, 0, dev.width(), dev.height(), GL_COLOR_BUFFER_BIT,
                                     GL_LINEAR);
    if (scissor) {
        state->vtkglEnable(GL_SCISSOR_TEST);
        f->glEnable(GL_SCISSOR_TEST);
    }
    state->Pop();
    m_inPaint = false;
}

void VtkViewWidget::cleanupContext() {
    if (m_window && m_contextReady) {
        m_window->Finalize();
        m_window->SetReadyForRendering(false);
    }
    m_contextReady = false;
}

void VtkViewWidget::forwardMouse(QMouseEvent* e, unsigned long id, int repeat) {
    const double dpr = devicePixelRatioF();
    const QPointF p = e->position() * dpr;
    const auto mods = e->modifiers();
    m_interactor->SetAltKey(mods.testFlag(Qt::AltModifier) ? 1 : 0);
    m_interactor->SetEventInformationFlipY(int(p.x()), int(p.y()), mods.testFlag(Qt::ControlModifier) ? 1 : 0,
                                           mods.testFlag(Qt::ShiftModifier) ? 1 : 0, 0, repeat);
    m_interactor->InvokeEvent(id, e);
}

void VtkViewWidget::mousePressEvent(QMouseEvent* e) {
    switch (e->button()) {
    case Qt::LeftButton: forwardMouse(e, vtkCommand::LeftButtonPressEvent, 0); break;
    case Qt::MiddleButton: forwardMouse(e, vtkCommand::MiddleButtonPressEvent, 0); break;
    case Qt::RightButton: forwardMouse(e, vtkCommand::RightButtonPressEvent, 0); break;
    default: break;
    }
}

void VtkViewWidget::mouseDoubleClickEvent(QMouseEvent* e) {
    switch (e->button()) {
    case Qt::LeftButton: forwardMouse(e, vtkCommand::LeftButtonPressEvent, 1); break;
    case Qt::MiddleButton: forwardMouse(e, vtkCommand::MiddleButtonPressEvent, 1); break;
    case Qt::RightButton: forwardMouse(e, vtkCommand::RightButtonPressEvent, 1); break;
    default: break;
    }
}

void VtkViewWidget::mouseReleaseEvent(QMouseEvent* e) {
    switch (e->button()) {
    case Qt::LeftButton: forwardMouse(e, vtkCommand::LeftButtonReleaseEvent, 0); break;
    case Qt::MiddleButton: forwardMouse(e, vtkCommand::MiddleButtonReleaseEvent, 0); break;
    case Qt::RightButton: forwardMouse(e, vtkCommand::RightButtonReleaseEvent, 0); break;
    default: break;
    }
}

void VtkViewWidget::mouseMoveEvent(QMouseEvent* e) { forwardMouse(e, vtkCommand::MouseMoveEvent, 0); }

void VtkViewWidget::wheelEvent(QWheelEvent* e) {
    const double dpr = devicePixelRatioF();
    const QPointF p = e->position() * dpr;
    const auto mods = e->modifiers();
    m_interactor->SetAltKey(mods.testFlag(Qt::AltModifier) ? 1 : 0);
    m_interactor->SetEventInformationFlipY(int(p.x()), int(p.y()), mods.testFlag(Qt::ControlModifier) ? 1 : 0,
                                           mods.testFlag(Qt::ShiftModifier) ? 1 : 0);
    const int dy = e->angleDelta().y();
    if (dy > 0) m_interactor->InvokeEvent(vtkCommand::MouseWheelForwardEvent, e);
    else if (dy < 0) m_interactor->InvokeEvent(vtkCommand::MouseWheelBackwardEvent, e);
    e->accept();
}

void VtkViewWidget::keyPressEvent(QKeyEvent* e) {
    const auto mods = e->modifiers();
    const QString text = e->text();
    const char ascii = text.isEmpty() ? 0 : text.at(0).toLatin1();
    std::string sym = keySym(e->key()) ? keySym(e->key()) : (ascii > 32 ? std::string(1, ascii) : std::string());
    m_interactor->SetAltKey(mods.testFlag(Qt::AltModifier) ? 1 : 0);
    m_interactor->SetKeyEventInformation(mods.testFlag(Qt::ControlModifier) ? 1 : 0,
                                         mods.testFlag(Qt::ShiftModifier) ? 1 : 0, ascii, e->count(),
                                         sym.empty() ? nullptr : sym.c_str());
    m_interactor->InvokeEvent(vtkCommand::KeyPressEvent, e);
    if (ascii) m_interactor->InvokeEvent(vtkCommand::CharEvent, e);
}

void VtkViewWidget::keyReleaseEvent(QKeyEvent* e) {
    const auto mods = e->modifiers();
    const QString text = e->text();
    const char ascii = text.isEmpty() ? 0 : text.at(0).toLatin1();
    std::string sym = keySym(e->key()) ? keySym(e->key()) : (ascii > 32 ? std::string(1, ascii) : std::string());
    m_interactor->SetKeyEventInformation(mods.testFlag(Qt::ControlModifier) ? 1 : 0,
                                         mods.testFlag(Qt::ShiftModifier) ? 1 : 0, ascii, e->count(),
                                         sym.empty() ? nullptr : sym.c_str());
    m_interactor->InvokeEvent(vtkCommand::KeyReleaseEvent, e);
}

void VtkViewWidget::enterEvent(QEnterEvent* e) {
    m_interactor->InvokeEvent(vtkCommand::EnterEvent, e);
    QOpenGLWidget::enterEvent(e);
}

void VtkViewWidget::leaveEvent(QEvent* e) {
    m_interactor->InvokeEvent(vtkCommand::LeaveEvent, e);
    QOpenGLWidget::leaveEvent(e);
}

} // namespace trephine::viewer
