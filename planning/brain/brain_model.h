// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The brain model of a case: the CT's intracranial cavity, the MRI registered into the CT, the
/// brain mask resampled into CT space, and the brain's tetrahedral mesh (positions in CT patient
/// mm, volume coordinates in the MRI's voxel-index space). Files in the case folder:
///   cavity.nrrd, brain_mask_ct.nrrd   masks on the CT grid
///   mri_to_ct.tfm                     ITK transform, LPS, CT (fixed) points → MRI (moving) points
///   brain.vtu                         the mesh
/// and a "brain" section in case.json with the fit figures.
#include <functional>
#include <string>

#include "planning/brain/registration.h"
#include "simulation/mesh/tetgen_mesher.h"

namespace trephine::brain {

struct BrainModelOptions {
    int targetTets = 50000;
    CavityOptions cavity;
    RegistrationOptions registration;
};

struct BrainModelReport {
    RegistrationResult registration;
    MeshQuality quality;
    int maskComponents = 0;
    double secondsSegmentation = 0, secondsMeshing = 0;
    std::string text() const;
};

using Progress = std::function<void(double, const std::string&)>;

/// Meshes a 0/1 mask (its largest component; `components` tells how many there were) to about
/// `targetTets`; volume coordinates from `volumeIndexOf(patient point)`.
TetMesh meshMask(const Image& mask, int targetTets, const std::function<glm::dvec3(const glm::dvec3&)>& volumeIndexOf,
                 int* components = nullptr, const Progress& progress = {});

/// Builds the brain model of the case folder (needs its CT, MRI and brain mask) and writes it
/// into the folder (each file atomically, case.json last).
BrainModelReport buildBrainModel(const std::string& caseFolder, const BrainModelOptions& opt, const Progress& progress = {});

} // namespace trephine::brain
