// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Registering the MRI into the CT patient frame (ITK, all of it in registration.cpp).
///
/// Different people (the default case): an affine registration of the MRI brain mask to the CT's
/// intracranial cavity (mean squares on smoothed masks, moments initialisation with the volume
/// ratio as scale, three resolutions), then a refinement with Mattes mutual information on the
/// images restricted to the cavity (kept only if it does not worsen the mask overlap).
/// Same patient: rigid + Mattes MI.
#include <functional>
#include <string>

#include <glm/glm.hpp>

#include "planning/brain/masks.h"

namespace trephine::brain {

struct RegistrationOptions {
    bool samePatient = false;
    int iterations = 150;      ///< per resolution level
    bool refineWithMutualInformation = true;
};

struct RegistrationResult {
    /// Maps CT patient points (LPS mm) to MRI patient points: ITK's fixed → moving transform.
    glm::dmat4 ctToMri{1.0};
    Overlap initial, affine, final;
    bool miKept = false;
    double seconds = 0;
    std::string log; ///< one line per stage
};

/// `cavity` and `ct` share the CT grid; `brainMask` and `mri` the MRI grid.
RegistrationResult registerMriToCt(const Image& ct, const Image& cavity, const Image& mri, const Image& brainMask,
                                   const RegistrationOptions& opt,
                                   const std::function<void(double, const std::string&)>& progress = {});

/// The brain mask resampled into the CT grid through `ctToMri`.
Image brainMaskInCt(const Image& brainMask, const ImageGeometry& ctGrid, const glm::dmat4& ctToMri);

/// ITK transform files (.tfm text or .h5), LPS, fixed (CT) → moving (MRI). Written atomically.
void writeTransform(const glm::dmat4& ctToMri, const std::string& path);
glm::dmat4 readTransform(const std::string& path);

} // namespace trephine::brain
