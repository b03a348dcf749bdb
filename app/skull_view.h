// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// An off-screen view of the drilled skull as the trainer sees it (refined bone isosurface, the
/// drill with its shadow, the planned trajectory), for replays' frames, the haptics benchmark's
/// rendering load and the session report's snapshots. Needs an X display (Xvfb will do).
#include <cmath>
#include <memory>

#include <vtkCamera.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>

#include "app/session/craniotomy_setup.h"
#include "viewer/core/offscreen.h"
#include "viewer/core/scenes.h"

namespace trephine::app {

using session::CraniotomySetup;
using session::toolMatrix;

/// An off-screen view of the drilled skull: refined bone isosurface, the drill with its shadow.
struct SkullView {
    vtkSmartPointer<vtkRenderWindow> window;
    vtkSmartPointer<vtkRenderer> renderer = vtkSmartPointer<vtkRenderer>::New();
    std::unique_ptr<viewer::VolumeScene> scene;
    SkullView(const Image& ct, const CraniotomySetup& s, int size, const drill::BurrSpec& burr, double stepMm = 1.0,
              double distanceMm = 170.0)
        : window(viewer::newOffscreenWindow(size, size * 3 / 4)) {
        window->AddRenderer(renderer);
        scene = std::make_unique<viewer::VolumeScene>(renderer);
        scene->setImage(ct, viewer::builtinPreset("CT-Bone"));
        scene->setMode(viewer::VolumeMode::Isosurface);
        scene->setSampleDistance(stepMm);
        if (s.craniotomy) {
            viewer::TrajectoryOverlay o;
            o.entry = s.craniotomy->centre;
            o.target = s.craniotomy->centre - s.craniotomy->normal * 60.0;
            o.craniotomyRadiusMm = s.craniotomy->radiusMm;
            scene->setTrajectories({o});
        }
        vtkCamera* cam = renderer->GetActiveCamera();
        const glm::dvec3 ref = std::abs(s.outward.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, -1, 0);
        const glm::dvec3 eye = s.entry + glm::normalize(s.outward * 1.0 + glm::normalize(glm::cross(s.outward, glm::cross(ref, s.outward))) * 0.45) * distanceMm;
        cam->SetFocalPoint(s.entry.x, s.entry.y, s.entry.z);
        cam->SetPosition(eye.x, eye.y, eye.z);
        cam->SetViewUp(ref.x, ref.y, ref.z);
        cam->SetViewAngle(30);
        renderer->ResetCameraClippingRange();
        scene->setDrill(burr, toolMatrix({s.entry + s.outward * 10.0, s.outward}));
    }
    void render() {
        renderer->ResetCameraClippingRange();
        window->Render();
    }
};

} // namespace trephine::app
