// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The styles study (`trephine bench styles`): frame time of the default CT through the VTK path
/// (RigidVolumeMapper) with lit-sphere styles against VTK's own shading in the same mapper, in
/// full volume rendering and in the refined isosurface, at 512² and 1000²; the agreement of
/// each styled frame with the CPU reference; and the designer's update while the light is
/// dragged (synthesis, upload, frame and read-back at 256²) through the GPU path, against the
/// CPU reference it replaced.
#include <ostream>
#include <string>
#include <vector>

namespace trephine::bench {

struct StyleStudyOptions {
    std::string caseDir;               ///< the case whose CT to draw
    std::vector<int> sizes = {512, 1000};
    double stepMm = 0.5;               ///< sample distance of the FVR frames
    double isoStepMm = 2.0;            ///< of the isosurface frames (exact crossings: thin bone is found at any step)
    int frames = 3;                    ///< timed frames per configuration (median)
    int drags = 12;                    ///< light positions of the designer's drag
    std::string csv;
};

int runStyleStudy(const StyleStudyOptions& opt, std::ostream& out);

} // namespace trephine::bench
