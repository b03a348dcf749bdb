// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Where off-screen OpenGL comes from: GLX on an X server (Xvfb here, VTK's own window), or EGL
/// without any display (a VTK generic window on an EGL context we make). Debian's VTK 9.1 is
/// built for GLX only; EGL is how a datacenter GPU (NVIDIA's libEGL_nvidia, no X driver) renders
/// the skull: NVIDIA's GLX client finds no framebuffer config on Xvfb.
///
/// TREPHINE_GL=glx|egl|auto (default auto: GLX where DISPLAY is set, else EGL where a device
/// initialises). TREPHINE_EGL_DEVICE=N picks the N-th EGL device (default: the first that is
/// not a software device, else the software one).
#include <string>

#include <vtkSmartPointer.h>

class vtkRenderWindow;

namespace trephine::viewer {

enum class GlBackend { Unavailable, Glx, Egl }; // (not None: X11 defines it)
const char* toString(GlBackend b); ///< "none", "GLX", "EGL"

/// The backend off-screen windows use in this process (decided once; EGL is probed by
/// initialising a display).
GlBackend offscreenBackend();
/// Why there is no backend (offscreenBackend() == Unavailable), or how EGL was set up ("EGL device 0 of
/// 2 (EGL_NV_device_cuda), OpenGL core 4.5 context"): for error messages and `info --gl`.
std::string offscreenBackendNote();

/// A VTK render window drawing into its own framebuffer on a fresh EGL context (one per window,
/// destroyed with it). Throws Error when EGL cannot make one.
vtkSmartPointer<vtkRenderWindow> newEglWindow(int width, int height);

} // namespace trephine::viewer
