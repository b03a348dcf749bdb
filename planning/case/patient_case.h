// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The patient case: a folder holding `case.json` and the volumes as NRRD (the cache), later also
/// the mesh, the registration and the plans.
///
///   case.json        {"format": "trephine-case", "version": 1, "name", "created", "volumes": {...}}
///   ct.nrrd          the CT in HU (int16), LPS patient frame
///   mri.nrrd         the MRI as read (its own patient frame; registration is a later step)
///   brain_mask.nrrd  the brain segmentation on the MRI grid (uint8, 0/1)

#include <optional>
#include <string>

#include "planning/case/image_io.h"

namespace trephine {

/// Where the packaged real scans of the default case live (shared/DATA.md).
struct DefaultCaseSources {
    std::string ct = "/usr/share/doc/invesalius-examples/examples/Cranium.inv3";
    std::string mri = "/usr/share/mricron/templates/ch2.nii.gz";
    std::string brainMask = "/usr/share/mricron/templates/ch2bet.nii.gz";
    /// Throws Error naming the missing file and the Debian package that provides it.
    void check() const;
};

struct CaseBuildOptions {
    std::string ct;                  ///< required
    std::string mri;                 ///< optional
    std::string brainMask;           ///< optional; needs mri, must share its grid; voxels > 0 are brain
                                     ///< (a binary mask or a skull-stripped MRI such as ch2bet)
    std::string name = "case";
    bool force = false;              ///< rebuild even when an up-to-date case exists
};

struct CaseVolumeInfo {
    std::string file;   ///< relative to the case folder
    std::string source; ///< the file it was built from
    std::string sourceStamp; ///< size and mtime of the source, to decide reuse
};

/// A loaded (or freshly built) case. Volumes are loaded on demand by the accessors.
class PatientCase {
  public:
    /// Opens an existing case folder; throws Error naming the folder/file on any problem.
    static PatientCase open(const std::string& folder);
    /// The case.json text of a case in `folder` (`file` names it in errors); does not look at
    /// the folder's files (open() then checks that the volumes it names are there).
    static PatientCase fromJson(const std::string& text, const std::string& folder, const std::string& file);

    const std::string& folder() const { return m_folder; }
    const std::string& name() const { return m_name; }
    bool hasMri() const { return m_mri.has_value(); }
    bool hasBrainMask() const { return m_brainMask.has_value(); }
    const CaseVolumeInfo& ctInfo() const { return m_ct; }

    /// Loads the CT (cached after the first call).
    const Image& ct() const;
    const Image& mri() const;       ///< precondition: hasMri()
    const Image& brainMask() const; ///< precondition: hasBrainMask()
    std::optional<double> ctWindowLevel, ctWindowWidth;

    // The brain model's files (case.json's "brain" object, written by brain::buildBrainModel):
    // each path is absolute in the case folder, as case.json names it.
    /// Whether the case has a brain model whose files are all there.
    bool hasBrainModel() const;
    /// The brain's tetrahedral mesh (VTU). Throws Error naming the case and what to run when the
    /// case has no brain model or the file named is missing.
    std::string brainMeshPath() const;
    std::string brainMaskCtPath() const; ///< the brain mask on the CT grid (NRRD); throws as brainMeshPath
    std::string cavityPath() const;      ///< the intracranial cavity on the CT grid (NRRD); throws as brainMeshPath
    std::string transformPath() const;   ///< CT → MRI registration (ITK .tfm); throws as brainMeshPath
    /// The case's surgical plan (autosaved by Planning): a path in the folder whether or not the
    /// plan exists yet.
    std::string planPath() const;
    /// Structures at risk (case.json "risk"): each a signed distance map on the CT grid.
    struct RiskFile {
        std::string name, sdf; ///< sdf: relative to the folder
    };
    const std::vector<RiskFile>& riskFiles() const { return m_risk; }
    /// The file of a structure; throws Error naming it when missing.
    std::string riskPath(const RiskFile& f) const;
    static constexpr const char* kPlanFile = "plan.json";

  private:
    std::string m_folder, m_name;
    CaseVolumeInfo m_ct;
    std::optional<CaseVolumeInfo> m_mri, m_brainMask;
    struct BrainFiles {
        std::string mesh, brainMaskCt, cavity, transform; ///< relative to the folder
    };
    std::optional<BrainFiles> m_brain;
    std::vector<RiskFile> m_risk;
    std::string brainFile(const std::string BrainFiles::*which, const char* what) const;
    mutable std::optional<Image> m_ctImage, m_mriImage, m_maskImage;
};

struct CaseBuildResult {
    std::string folder;
    bool reused = false; ///< an up-to-date case was already there
};

/// Builds a case into `outFolder` (atomically: a temporary sibling folder, then rename; an old
/// case there is replaced only once the new one is complete). Reuses an up-to-date case unless
/// `force`. Throws Error on bad input; the old folder stays as it was.
CaseBuildResult buildCase(const CaseBuildOptions& opts, const std::string& outFolder, const ProgressFn& progress = {});

/// The options of the default case from the packaged scans.
CaseBuildOptions defaultCaseOptions(const DefaultCaseSources& src = {});

} // namespace trephine
