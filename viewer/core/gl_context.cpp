// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/gl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <dlfcn.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkObjectFactory.h>
#include <vtkOpenGLState.h>
#include <vtk_glew.h>

#include "simulation/common/error.h"

namespace trephine::viewer {
namespace {

/// libEGL.so.1 (glvnd's loader, or a vendor's) opened at run time: the desktop build links no
/// EGL, and a machine without it still renders through GLX.
struct EglApi {
    void* lib = nullptr;
    PFNEGLGETPROCADDRESSPROC GetProcAddress = nullptr;
    PFNEGLQUERYSTRINGPROC QueryString = nullptr;
    PFNEGLGETDISPLAYPROC GetDisplay = nullptr;
    PFNEGLINITIALIZEPROC Initialize = nullptr;
    PFNEGLBINDAPIPROC BindAPI = nullptr;
    PFNEGLCHOOSECONFIGPROC ChooseConfig = nullptr;
    PFNEGLCREATECONTEXTPROC CreateContext = nullptr;
    PFNEGLDESTROYCONTEXTPROC DestroyContext = nullptr;
    PFNEGLCREATEPBUFFERSURFACEPROC CreatePbufferSurface = nullptr;
    PFNEGLDESTROYSURFACEPROC DestroySurface = nullptr;
    PFNEGLMAKECURRENTPROC MakeCurrent = nullptr;
    PFNEGLGETCURRENTCONTEXTPROC GetCurrentContext = nullptr;
    PFNEGLGETERRORPROC GetError = nullptr;
    PFNEGLQUERYDEVICESEXTPROC QueryDevices = nullptr;
    PFNEGLQUERYDEVICESTRINGEXTPROC QueryDeviceString = nullptr;
    PFNEGLGETPLATFORMDISPLAYEXTPROC GetPlatformDisplay = nullptr;
};

/// libEGL.so.1, opened once for everything here (the display, the GLEW and Qt shims); null
/// where there is none (dlerror() said why the first time).
void* eglLibrary(std::string* why = nullptr) {
    static std::string error;
    static void* lib = [] {
        void* l = dlopen("libEGL.so.1", RTLD_NOW | RTLD_LOCAL);
        if (!l) error = dlerror();
        return l;
    }();
    if (why) *why = error;
    return lib;
}

template <class F> bool sym(void* lib, const char* name, F& f) {
    f = reinterpret_cast<F>(dlsym(lib, name));
    return f != nullptr;
}

std::string hexError(EGLint e) {
    char b[16];
    std::snprintf(b, sizeof b, "0x%04x", unsigned(e));
    return b;
}

/// The process's EGL display, made once.
struct EglDisplay {
    EglApi api;
    EGLDisplay display = EGL_NO_DISPLAY;
    EGLConfig config = nullptr;
    std::string note; ///< how it was made, or why not
    bool ok = false;
};

bool hasWord(const char* list, const char* word) {
    if (!list) return false;
    const std::size_t n = std::strlen(word);
    for (const char* p = list; (p = std::strstr(p, word)); p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
    return false;
}

EglDisplay makeDisplay() {
    EglDisplay d;
    EglApi& a = d.api;
    std::string why;
    a.lib = eglLibrary(&why);
    if (!a.lib) {
        d.note = "EGL: libEGL.so.1 not found (" + why + ")";
        return d;
    }
    if (!(sym(a.lib, "eglGetProcAddress", a.GetProcAddress) && sym(a.lib, "eglQueryString", a.QueryString) &&
          sym(a.lib, "eglGetDisplay", a.GetDisplay) && sym(a.lib, "eglInitialize", a.Initialize) &&
          sym(a.lib, "eglBindAPI", a.BindAPI) && sym(a.lib, "eglChooseConfig", a.ChooseConfig) &&
          sym(a.lib, "eglCreateContext", a.CreateContext) && sym(a.lib, "eglDestroyContext", a.DestroyContext) &&
          sym(a.lib, "eglCreatePbufferSurface", a.CreatePbufferSurface) &&
          sym(a.lib, "eglDestroySurface", a.DestroySurface) && sym(a.lib, "eglMakeCurrent", a.MakeCurrent) &&
          sym(a.lib, "eglGetCurrentContext", a.GetCurrentContext) && sym(a.lib, "eglGetError", a.GetError))) {
        d.note = "EGL: libEGL.so.1 lacks EGL 1.4 entry points";
        return d;
    }
    const char* clientExt = a.QueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    a.QueryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(a.GetProcAddress("eglQueryDevicesEXT"));
    a.QueryDeviceString =
        reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(a.GetProcAddress("eglQueryDeviceStringEXT"));
    a.GetPlatformDisplay =
        reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(a.GetProcAddress("eglGetPlatformDisplayEXT"));

    // Candidates: the devices (hardware first, or the one TREPHINE_EGL_DEVICE names), then the
    // default display.
    struct Candidate {
        EGLDisplay display;
        std::string what;
    };
    std::vector<Candidate> candidates;
    if (hasWord(clientExt, "EGL_EXT_platform_device") && a.QueryDevices && a.GetPlatformDisplay) {
        EGLDeviceEXT devices[16];
        EGLint n = 0;
        if (a.QueryDevices(16, devices, &n) && n > 0) {
            std::vector<Candidate> hardware, software;
            const char* want = std::getenv("TREPHINE_EGL_DEVICE");
            for (EGLint i = 0; i < n; ++i) {
                const char* ext = a.QueryDeviceString ? a.QueryDeviceString(devices[i], EGL_EXTENSIONS) : nullptr;
                const bool soft = hasWord(ext, "EGL_MESA_device_software");
                std::string what = "EGL device " + std::to_string(i) + " of " + std::to_string(n) +
                                   (soft ? " (software)" : hasWord(ext, "EGL_NV_device_cuda") ? " (NVIDIA, CUDA)" : "");
                EGLDisplay dp = a.GetPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
                if (dp == EGL_NO_DISPLAY) continue;
                if (want && *want) {
                    if (std::atoi(want) == i) hardware.insert(hardware.begin(), {dp, what});
                    continue;
                }
                (soft ? software : hardware).push_back({dp, what});
            }
            candidates.insert(candidates.end(), hardware.begin(), hardware.end());
            candidates.insert(candidates.end(), software.begin(), software.end());
        }
    }
    if (EGLDisplay dp = a.GetDisplay(EGL_DEFAULT_DISPLAY); dp != EGL_NO_DISPLAY)
        candidates.push_back({dp, "EGL default display"});

    std::string tried;
    for (const Candidate& c : candidates) {
        EGLint major = 0, minor = 0;
        if (!a.Initialize(c.display, &major, &minor)) {
            tried += (tried.empty() ? "" : "; ") + c.what + ": eglInitialize failed (" + hexError(a.GetError()) + ")";
            continue;
        }
        const EGLint attrs[] = {EGL_SURFACE_TYPE,
                                EGL_PBUFFER_BIT,
                                EGL_RENDERABLE_TYPE,
                                EGL_OPENGL_BIT,
                                EGL_RED_SIZE,
                                8,
                                EGL_GREEN_SIZE,
                                8,
                                EGL_BLUE_SIZE,
                                8,
                                EGL_ALPHA_SIZE,
                                8,
                                EGL_DEPTH_SIZE,
                                24,
                                EGL_NONE};
        EGLConfig cfg = nullptr;
        EGLint count = 0;
        if (!a.BindAPI(EGL_OPENGL_API) || !a.ChooseConfig(c.display, attrs, &cfg, 1, &count) || count < 1) {
            tried += (tried.empty() ? "" : "; ") + c.what + ": no RGBA8/depth-24 pbuffer config for desktop OpenGL";
            continue;
        }
        const char* vendor = a.QueryString(c.display, EGL_VENDOR);
        d.display = c.display;
        d.config = cfg;
        d.note = c.what + ", EGL " + std::to_string(major) + "." + std::to_string(minor) + " (" +
                 (vendor ? vendor : "?") + ")";
        d.ok = true;
        return d;
    }
    d.note = candidates.empty() ? "EGL: no display or device" : "EGL: " + tried;
    return d;
}

EglDisplay& eglDisplay() {
    static EglDisplay d = makeDisplay();
    return d;
}

/// An EGL context is current on this thread (ours, or Qt's on the eglfs platform).
bool eglContextCurrent() {
    void* lib = eglLibrary();
    auto current = lib ? reinterpret_cast<PFNEGLGETCURRENTCONTEXTPROC>(dlsym(lib, "eglGetCurrentContext")) : nullptr;
    return current && current() != EGL_NO_CONTEXT;
}

/// A generic VTK window that owns an EGL context and a 16×16 pbuffer. VTK draws into its own
/// framebuffer objects (no blit to the pbuffer); `capture` reads them back.
class EglRenderWindow : public vtkGenericOpenGLRenderWindow {
public:
    static EglRenderWindow* New();
    vtkTypeMacro(EglRenderWindow, vtkGenericOpenGLRenderWindow)

    void start(int width, int height) {
        EglDisplay& d = eglDisplay();
        const EGLint surf[] = {EGL_WIDTH, 16, EGL_HEIGHT, 16, EGL_NONE};
        m_surface = d.api.CreatePbufferSurface(d.display, d.config, surf);
        if (m_surface == EGL_NO_SURFACE)
            throw Error("EGL: eglCreatePbufferSurface failed (" + hexError(d.api.GetError()) + ") on " + d.note);
        // VTK 9.1 needs OpenGL 3.2 core; drivers give their newest core version for this.
        const EGLint ctx[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 2,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
        d.api.BindAPI(EGL_OPENGL_API);
        m_context = d.api.CreateContext(d.display, d.config, EGL_NO_CONTEXT, ctx);
        if (m_context == EGL_NO_CONTEXT)
            throw Error("EGL: no OpenGL 3.2 core context (" + hexError(d.api.GetError()) + ") on " + d.note);
        MakeCurrent();
        SetReadyForRendering(false);
        SetFrameBlitModeToNoBlit();
        SetMultiSamples(0);
        SetOwnContext(0);
        SetSize(width, height);
        SetMapped(1);
        SetIsDirect(1);
        SetSupportsOpenGL(1);
        GetState()->Reset();
        SetReadyForRendering(true);
        SetForceMaximumHardwareLineWidth(1);
        OpenGLInitContext();
        if (!Initialized)
            throw Error("EGL: VTK could not initialise OpenGL on " + d.note + " (see VTK's message above)");
        GetState()->vtkglDepthFunc(GL_LEQUAL);
    }

    void MakeCurrent() override {
        if (m_context == EGL_NO_CONTEXT) return;
        EglDisplay& d = eglDisplay();
        if (d.api.GetCurrentContext() != m_context) d.api.MakeCurrent(d.display, m_surface, m_surface, m_context);
    }
    void ReleaseCurrent() override {
        EglDisplay& d = eglDisplay();
        d.api.MakeCurrent(d.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
    bool IsCurrent() override {
        return m_context != EGL_NO_CONTEXT && eglDisplay().api.GetCurrentContext() == m_context;
    }
    int SupportsOpenGL() override { return 1; }
    vtkTypeBool IsDirect() override { return 1; }

protected:
    EglRenderWindow() = default;
    ~EglRenderWindow() override {
        if (m_context == EGL_NO_CONTEXT) return;
        MakeCurrent();
        Finalize(); // VTK's GL objects go while their context is current
        SetReadyForRendering(false);
        EglDisplay& d = eglDisplay();
        ReleaseCurrent();
        d.api.DestroyContext(d.display, m_context);
        if (m_surface != EGL_NO_SURFACE) d.api.DestroySurface(d.display, m_surface);
        m_context = EGL_NO_CONTEXT;
    }

private:
    EGLContext m_context = EGL_NO_CONTEXT;
    EGLSurface m_surface = EGL_NO_SURFACE;
};
vtkStandardNewMacro(EglRenderWindow)

struct Decision {
    GlBackend backend = GlBackend::Unavailable;
    std::string note;
};

Decision decide() {
    const char* env = std::getenv("TREPHINE_GL");
    const std::string want = env ? env : "auto";
    const char* dpy = std::getenv("DISPLAY");
    const bool x = dpy && *dpy;
    if (want == "glx") {
        if (x) return {GlBackend::Glx, std::string("GLX on X display ") + dpy + " (TREPHINE_GL=glx)"};
        return {GlBackend::Unavailable, "TREPHINE_GL=glx but DISPLAY is not set (run under xvfb-run -a)"};
    }
    if (want != "egl" && want != "auto")
        return {GlBackend::Unavailable, "TREPHINE_GL='" + want + "' is not one of glx, egl, auto"};
    if (want == "auto" && x) return {GlBackend::Glx, std::string("GLX on X display ") + dpy};
    EglDisplay& d = eglDisplay();
    if (d.ok) return {GlBackend::Egl, d.note};
    return {GlBackend::Unavailable, (want == "egl" ? "TREPHINE_GL=egl: " : "no X display (DISPLAY unset) and ") + d.note};
}

const Decision& decision() {
    static const Decision d = decide();
    return d;
}

} // namespace

const char* toString(GlBackend b) {
    switch (b) {
    case GlBackend::Glx: return "GLX";
    case GlBackend::Egl: return "EGL";
    case GlBackend::Unavailable: break;
    }
    return "none";
}

GlBackend offscreenBackend() { return decision().backend; }
std::string offscreenBackendNote() { return decision().note; }

vtkSmartPointer<vtkRenderWindow> newEglWindow(int width, int height) {
    if (!eglDisplay().ok) throw Error(eglDisplay().note);
    vtkSmartPointer<EglRenderWindow> w = vtkSmartPointer<EglRenderWindow>::New();
    w->start(width, height);
    return w;
}

} // namespace trephine::viewer

/// VTK 9.1 calls glewInit() after making a context current; Debian's GLEW (built for GLX) then
/// asks GLX for the current display and, on an EGL context, fails with "Missing GLX display"
/// after it has loaded every OpenGL entry point. This executable-level definition (exported, see
/// viewer/CMakeLists.txt) runs GLEW's own and forgives that one GLX-only failure while an EGL
/// context is current (ours, or Qt's on eglfs); everything else passes through unchanged.
extern "C" GLenum GLEWAPIENTRY glewInit(void) {
    using Fn = GLenum (*)(void);
    static Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "glewInit"));
    if (!real) return GLEW_ERROR_NO_GL_VERSION;
    const GLenum r = real();
    if (r == GLEW_ERROR_NO_GLX_DISPLAY && trephine::viewer::eglContextCurrent()) return GLEW_OK;
    return r;
}

// Qt's GUI on a GPU server without a display: Qt's `minimalegl` platform asks EGL for a window
// config and a window surface on the native window 0, which an EGL device (NVIDIA's, Mesa's
// surfaceless) does not have. With TREPHINE_EGL_SCREEN=WxH set, these two executable-level
// definitions (exported, viewer/CMakeLists.txt) ask for pbuffer configs instead and give a
// W×H pbuffer as the "screen": the widgets draw as on a screen that nobody sees, which is what
// measuring the real simulator view there needs. Unset, both pass straight through.
namespace {
void* realEgl(const char* name) {
    void* lib = trephine::viewer::eglLibrary();
    return lib ? dlsym(lib, name) : nullptr;
}
bool pbufferScreen(int& w, int& h) {
    const char* s = std::getenv("TREPHINE_EGL_SCREEN");
    return s && std::sscanf(s, "%dx%d", &w, &h) == 2 && w > 0 && h > 0;
}
} // namespace

extern "C" EGLBoolean eglChooseConfig(EGLDisplay dpy, const EGLint* attribs, EGLConfig* configs, EGLint size,
                                      EGLint* count) {
    static auto real = reinterpret_cast<PFNEGLCHOOSECONFIGPROC>(realEgl("eglChooseConfig"));
    if (!real) return EGL_FALSE;
    int w = 0, h = 0;
    if (!attribs || !pbufferScreen(w, h)) return real(dpy, attribs, configs, size, count);
    std::vector<EGLint> a;
    for (const EGLint* p = attribs; *p != EGL_NONE; p += 2) {
        a.push_back(p[0]);
        a.push_back(p[0] == EGL_SURFACE_TYPE && (p[1] & EGL_WINDOW_BIT) ? (p[1] & ~EGL_WINDOW_BIT) | EGL_PBUFFER_BIT : p[1]);
    }
    a.push_back(EGL_NONE);
    return real(dpy, a.data(), configs, size, count);
}

extern "C" EGLSurface eglCreateWindowSurface(EGLDisplay dpy, EGLConfig config, EGLNativeWindowType win,
                                             const EGLint* attribs) {
    static auto real = reinterpret_cast<PFNEGLCREATEWINDOWSURFACEPROC>(realEgl("eglCreateWindowSurface"));
    static auto pbuffer = reinterpret_cast<PFNEGLCREATEPBUFFERSURFACEPROC>(realEgl("eglCreatePbufferSurface"));
    int w = 0, h = 0;
    if (!pbufferScreen(w, h) || !pbuffer) return real ? real(dpy, config, win, attribs) : EGL_NO_SURFACE;
    const EGLint a[] = {EGL_WIDTH, w, EGL_HEIGHT, h, EGL_NONE};
    return pbuffer(dpy, config, a);
}
