// SPDX-License-Identifier: GPL-2.0-or-later
#include "app/glx_probe.h"

#include <GL/gl.h>
#include <GL/glx.h>
#include <X11/Xlib.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace trephine::app {

namespace {

int errors = 0;
int onXError(Display*, XErrorEvent* e) {
    ++errors;
    std::printf("  X error: code %d, request %d.%d\n", int(e->error_code), int(e->request_code), int(e->minor_code));
    return 0;
}

const char* str(const char* s) { return s ? s : "(none)"; }

} // namespace

int probeGlx() {
    const char* name = std::getenv("DISPLAY");
    std::printf("DISPLAY=%s, __GLX_VENDOR_LIBRARY_NAME=%s\n", str(name), str(std::getenv("__GLX_VENDOR_LIBRARY_NAME")));
    Display* d = XOpenDisplay(nullptr);
    if (!d) {
        std::printf("cannot open the X display\n");
        return 2;
    }
    XSetErrorHandler(onXError);
    const int screen = DefaultScreen(d);
    int eb = 0, ev = 0, major = 0, minor = 0;
    const bool glx = glXQueryExtension(d, &eb, &ev) && glXQueryVersion(d, &major, &minor);
    std::printf("GLX extension: %s, version %d.%d\n", glx ? "yes" : "no", major, minor);
    if (!glx) {
        XCloseDisplay(d);
        return 3;
    }
    std::printf("server vendor: %s, version %s\n", str(glXQueryServerString(d, screen, GLX_VENDOR)), str(glXQueryServerString(d, screen, GLX_VERSION)));
    std::printf("client vendor: %s, version %s\n", str(glXGetClientString(d, GLX_VENDOR)), str(glXGetClientString(d, GLX_VERSION)));
    int n = 0;
    GLXFBConfig* all = glXGetFBConfigs(d, screen, &n);
    std::printf("framebuffer configs: %d\n", n);
    for (int i = 0; i < n && i < 6; ++i) {
        int r = 0, g = 0, b = 0, a = 0, z = 0, s = 0, db = 0, draw = 0, render = 0, vis = 0;
        glXGetFBConfigAttrib(d, all[i], GLX_RED_SIZE, &r);
        glXGetFBConfigAttrib(d, all[i], GLX_GREEN_SIZE, &g);
        glXGetFBConfigAttrib(d, all[i], GLX_BLUE_SIZE, &b);
        glXGetFBConfigAttrib(d, all[i], GLX_ALPHA_SIZE, &a);
        glXGetFBConfigAttrib(d, all[i], GLX_DEPTH_SIZE, &z);
        glXGetFBConfigAttrib(d, all[i], GLX_STENCIL_SIZE, &s);
        glXGetFBConfigAttrib(d, all[i], GLX_DOUBLEBUFFER, &db);
        glXGetFBConfigAttrib(d, all[i], GLX_DRAWABLE_TYPE, &draw);
        glXGetFBConfigAttrib(d, all[i], GLX_RENDER_TYPE, &render);
        glXGetFBConfigAttrib(d, all[i], GLX_VISUAL_ID, &vis);
        std::printf("  config %d: rgba %d%d%d%d depth %d stencil %d double %d drawable 0x%x render 0x%x visual 0x%x\n", i, r, g, b, a, z, s, db,
                    draw, render, vis);
    }
    if (all) XFree(all);
    // What VTK 9.1's vtkXOpenGLRenderWindow asks for, one attribute more each time.
    struct Try {
        const char* what;
        std::vector<int> attrs;
    };
    const std::vector<Try> tries = {
        {"any", {}},
        {"window", {GLX_DRAWABLE_TYPE, GLX_WINDOW_BIT}},
        {"window rgba", {GLX_DRAWABLE_TYPE, GLX_WINDOW_BIT, GLX_RENDER_TYPE, GLX_RGBA_BIT}},
        {"+ rgb 1", {GLX_DRAWABLE_TYPE, GLX_WINDOW_BIT, GLX_RENDER_TYPE, GLX_RGBA_BIT, GLX_RED_SIZE, 1, GLX_GREEN_SIZE, 1, GLX_BLUE_SIZE, 1}},
        {"+ depth 1",
         {GLX_DRAWABLE_TYPE, GLX_WINDOW_BIT, GLX_RENDER_TYPE, GLX_RGBA_BIT, GLX_RED_SIZE, 1, GLX_GREEN_SIZE, 1, GLX_BLUE_SIZE, 1, GLX_DEPTH_SIZE, 1}},
        {"+ double buffer",
         {GLX_DRAWABLE_TYPE, GLX_WINDOW_BIT, GLX_RENDER_TYPE, GLX_RGBA_BIT, GLX_RED_SIZE, 1, GLX_GREEN_SIZE, 1, GLX_BLUE_SIZE, 1, GLX_DEPTH_SIZE, 1,
          GLX_DOUBLEBUFFER, True}},
        {"+ alpha 1",
         {GLX_DRAWABLE_TYPE, GLX_WINDOW_BIT, GLX_RENDER_TYPE, GLX_RGBA_BIT, GLX_RED_SIZE, 1, GLX_GREEN_SIZE, 1, GLX_BLUE_SIZE, 1, GLX_DEPTH_SIZE, 1,
          GLX_DOUBLEBUFFER, True, GLX_ALPHA_SIZE, 1}},
        {"+ stencil 8 (no alpha)",
         {GLX_DRAWABLE_TYPE, GLX_WINDOW_BIT, GLX_RENDER_TYPE, GLX_RGBA_BIT, GLX_RED_SIZE, 1, GLX_GREEN_SIZE, 1, GLX_BLUE_SIZE, 1, GLX_DEPTH_SIZE, 1,
          GLX_DOUBLEBUFFER, True, GLX_STENCIL_SIZE, 8}},
        {"pbuffer rgba", {GLX_DRAWABLE_TYPE, GLX_PBUFFER_BIT, GLX_RENDER_TYPE, GLX_RGBA_BIT}},
    };
    GLXFBConfig chosen = nullptr;
    for (const Try& t : tries) {
        std::vector<int> a = t.attrs;
        a.push_back(None);
        int m = 0;
        GLXFBConfig* c = glXChooseFBConfig(d, screen, a.data(), &m);
        std::printf("glXChooseFBConfig %-24s -> %d\n", t.what, m);
        if (c && m > 0 && std::string(t.what) == "+ double buffer") chosen = c[0];
        if (c) XFree(c);
    }
    int legacy[] = {GLX_RGBA, GLX_DOUBLEBUFFER, GLX_DEPTH_SIZE, 1, None};
    XVisualInfo* vi = glXChooseVisual(d, screen, legacy);
    std::printf("glXChooseVisual rgba double depth -> %s\n", vi ? "a visual" : "none");
    // A window and a context on the config VTK would take (or the legacy visual), and the
    // renderer it gets.
    GLXContext ctx = nullptr;
    XVisualInfo* v = chosen ? glXGetVisualFromFBConfig(d, chosen) : vi;
    if (v) {
        XSetWindowAttributes swa{};
        swa.colormap = XCreateColormap(d, RootWindow(d, v->screen), v->visual, AllocNone);
        const Window w = XCreateWindow(d, RootWindow(d, v->screen), 0, 0, 64, 64, 0, v->depth, InputOutput, v->visual, CWColormap, &swa);
        ctx = chosen ? glXCreateNewContext(d, chosen, GLX_RGBA_TYPE, nullptr, True) : glXCreateContext(d, v, nullptr, True);
        XSync(d, False);
        std::printf("context: %s (%s)\n", ctx ? "created" : "none", ctx ? (glXIsDirect(d, ctx) ? "direct" : "indirect") : "-");
        if (ctx && glXMakeCurrent(d, w, ctx)) {
            std::printf("GL_VENDOR %s\nGL_RENDERER %s\nGL_VERSION %s\n", reinterpret_cast<const char*>(glGetString(GL_VENDOR)),
                        reinterpret_cast<const char*>(glGetString(GL_RENDERER)), reinterpret_cast<const char*>(glGetString(GL_VERSION)));
            glXMakeCurrent(d, None, nullptr);
        } else if (ctx) {
            std::printf("glXMakeCurrent failed\n");
        }
        if (ctx) glXDestroyContext(d, ctx);
        XDestroyWindow(d, w);
        if (v != vi) XFree(v);
    }
    if (vi) XFree(vi);
    std::printf("X errors: %d\n", errors);
    XCloseDisplay(d);
    return ctx ? 0 : 4;
}

} // namespace trephine::app
