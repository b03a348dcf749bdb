// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Reading and writing scans. Every reader returns an Image in the LPS patient frame or throws
/// trephine::Error with a message that names the file and the problem.
///
/// Formats: InVesalius `.inv3` (our reader: libarchive + pugixml), and through ITK: DICOM series
/// (GDCM), NIfTI (`.nii`, `.nii.gz`), NRRD (`.nrrd`, `.nhdr`), MetaImage (`.mha`, `.mhd`).
/// Writers: NRRD (the case cache) and MHA.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "simulation/common/atomic_file.h"
#include "simulation/image/image.h"

namespace trephine {

/// Progress callback: fraction in [0, 1] and what is being done.
using ProgressFn = std::function<void(double fraction, const std::string& stage)>;

/// What a reader learnt beside the pixels.
struct ImageMeta {
    std::string format;      ///< "inv3", "nifti", "nrrd", "metaimage", "dicom"
    std::string description; ///< patient/study name or series description, if any
    std::optional<double> windowLevel, windowWidth;
    /// Value range the file *states* (inv3 `scalar_range`); may differ from the voxels' range.
    std::optional<std::pair<double, double>> statedRange;
    std::string seriesUid; ///< DICOM only
    /// NRRD key/value fields ("key:=value"), e.g. a 3D Slicer segmentation's Segment0_Name.
    std::vector<std::pair<std::string, std::string>> keyValues;
};

struct LoadedImage {
    Image image;
    ImageMeta meta;
};

/// InVesalius 3 project. The array's x (columns) is taken as patient Left, y (rows) as Anterior
/// (InVesalius flips DICOM rows, so the face lies toward +y, see shared/DATA.md) and z (slices)
/// as Superior; the origin puts the volume centre at patient (0, 0, 0), since the format stores
/// none. Only axial projects (orientation 1) are accepted.
LoadedImage readInv3(const std::string& path, const ProgressFn& progress = {});

/// Series found in a DICOM folder.
struct DicomSeries {
    std::string uid;
    std::string description;
    std::size_t fileCount = 0;
};
std::vector<DicomSeries> listDicomSeries(const std::string& folder);

/// Reads one DICOM series of `folder`. With an empty `seriesUid` the folder must hold exactly one
/// series; several give an Error listing their UIDs.
LoadedImage readDicomSeries(const std::string& folder, const std::string& seriesUid = {},
                            const ProgressFn& progress = {});

/// Reads any supported file or DICOM folder, choosing the reader by extension (folders: DICOM).
LoadedImage readImage(const std::string& path, const ProgressFn& progress = {});

/// Writes NRRD (`.nrrd`) or MetaImage (`.mha`) through ITK, atomically: a temporary name in the
/// same folder, then rename. `compress` uses gzip (NRRD) / zlib (MHA).
void writeImage(const Image& image, const std::string& path, bool compress = true,
                const std::vector<std::pair<std::string, std::string>>& keyValues = {});

/// Writes `image` as a DICOM series (one file per k slice) with the given series UID; for tests
/// and export. Pixel types int16/uint16/uint8 only.
void writeDicomSeries(const Image& image, const std::string& folder, const std::string& seriesUid,
                      const std::string& description);

} // namespace trephine
