// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The case's structures at risk: segmented once from the registered MRI (the ventricles, and the
/// sulcal CSF as an approximation of where the cortical vessels run: a vessel map from an
/// angiography would be the real thing), or added by the user as label masks; each saved in the
/// case as a signed distance map on the CT grid (risk_<name>.nrrd, float mm, negative inside)
/// and all together as one label map for 3D Slicer (risk_labels.nrrd), listed in case.json
/// under "risk".
#include <functional>
#include <string>
#include <vector>

#include "planning/case/patient_case.h"
#include "planning/risk/risk.h"

namespace trephine::brain {

struct RiskSegmentationReport {
    double csfThreshold = 0;                ///< MRI intensity below which brain-mask voxels are CSF
    double classMeans[3] = {0, 0, 0};       ///< CSF, grey matter, white matter (k-means on the MRI inside the brain)
    double ventriclesMl = 0, sulciMl = 0;
    double seconds = 0;
    std::string text() const;
};

/// Segments the ventricles and the sulcal CSF of a case with a brain model and writes them
/// (with progress). Throws Error naming what is missing.
RiskSegmentationReport segmentRiskStructures(const std::string& caseFolder,
                                             const std::function<void(double, const std::string&)>& progress = {});

/// Adds a user's label mask (any non-zero voxel inside) as the structure `name`. The mask must be
/// on the CT's grid (same size, spacing, origin and directions), or Error names what differs;
/// an empty mask is refused too. Replaces a structure of that name.
void addRiskMask(const std::string& caseFolder, const std::string& name, const std::string& maskPath);

/// The case's structures (empty when it has none).
std::vector<risk::Structure> loadRiskStructures(const PatientCase& c);

} // namespace trephine::brain
