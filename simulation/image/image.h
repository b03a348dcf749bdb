// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// The one image type of Trephine: a 3D scalar volume with its geometry in the LPS patient frame.
///
/// Frames used here:
///  - *index space*: continuous voxel indices (i, j, k); voxel centres sit at integers, i fastest
///    in memory.
///  - *patient frame*: LPS millimetres (x toward patient Left, y toward Posterior, z toward
///    Superior), as DICOM and ITK use.
/// The mapping is  p = origin + D · diag(spacing) · ijk,  where the columns of the 3×3 direction
/// matrix D are the patient-frame unit vectors of the i, j and k axes. No code may assume D = I.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <glm/glm.hpp>

#include "simulation/common/error.h"

namespace trephine {

/// Upper bounds past which dimensions are treated as corrupt rather than as a real scan.
inline constexpr int kMaxImageDim = 8192;
inline constexpr std::uint64_t kMaxImageVoxels = 1ull << 31;

/// Geometry of a volume: size, voxel spacing (mm), origin (patient mm of voxel (0,0,0)) and
/// direction (columns = patient directions of the index axes).
struct ImageGeometry {
    glm::ivec3 dims{0};
    glm::dvec3 spacing{1.0};
    glm::dvec3 origin{0.0};
    glm::dmat3 direction{1.0};

    /// Continuous index → patient (LPS mm).
    glm::dvec3 indexToPatient(const glm::dvec3& ijk) const { return origin + direction * (spacing * ijk); }
    /// Patient (LPS mm) → continuous index. Works for any invertible direction (oblique, flipped).
    glm::dvec3 patientToIndex(const glm::dvec3& p) const {
        return (glm::inverse(direction) * (p - origin)) / spacing;
    }
    /// 4×4 homogeneous index → patient matrix (column-major, GLM convention).
    glm::dmat4 indexToPatientMatrix() const;
    /// Patient-frame centre of the volume (centre of the middle voxel).
    glm::dvec3 centre() const { return indexToPatient(0.5 * glm::dvec3(dims - 1)); }
    /// Axis-aligned bounds, in the patient frame, of the voxel centres.
    std::pair<glm::dvec3, glm::dvec3> patientBounds() const;
    std::uint64_t voxelCount() const {
        return std::uint64_t(dims.x > 0 ? dims.x : 0) * std::uint64_t(dims.y > 0 ? dims.y : 0) *
               std::uint64_t(dims.z > 0 ? dims.z : 0);
    }
    std::size_t linearIndex(int i, int j, int k) const {
        return (std::size_t(k) * std::size_t(dims.y) + std::size_t(j)) * std::size_t(dims.x) + std::size_t(i);
    }
    bool containsIndex(const glm::ivec3& ijk) const {
        return ijk.x >= 0 && ijk.y >= 0 && ijk.z >= 0 && ijk.x < dims.x && ijk.y < dims.y && ijk.z < dims.z;
    }
    /// Throws Error (prefixed by `what`) for zero/negative/absurd dims, non-positive or non-finite
    /// spacing, and a singular or non-orthonormal direction.
    void validate(const std::string& what) const;
    /// True when both describe the same voxel grid within `tol` (mm and direction cosines).
    bool sameGrid(const ImageGeometry& o, double tol = 1e-4) const;
};

enum class PixelType : std::uint8_t { UInt8, Int16, UInt16, Int32, Float32 };
enum class Modality : std::uint8_t { Unknown, CT, MR, Mask };

const char* toString(PixelType t);
const char* toString(Modality m);
PixelType pixelTypeFromString(const std::string& s); ///< throws Error for an unknown name
Modality modalityFromString(const std::string& s);   ///< unknown names give Modality::Unknown
std::size_t pixelSize(PixelType t);

using PixelBuffer = std::variant<std::vector<std::uint8_t>, std::vector<std::int16_t>,
                                 std::vector<std::uint16_t>, std::vector<std::int32_t>, std::vector<float>>;

template <class T> struct PixelTypeOf;
template <> struct PixelTypeOf<std::uint8_t> { static constexpr PixelType value = PixelType::UInt8; };
template <> struct PixelTypeOf<std::int16_t> { static constexpr PixelType value = PixelType::Int16; };
template <> struct PixelTypeOf<std::uint16_t> { static constexpr PixelType value = PixelType::UInt16; };
template <> struct PixelTypeOf<std::int32_t> { static constexpr PixelType value = PixelType::Int32; };
template <> struct PixelTypeOf<float> { static constexpr PixelType value = PixelType::Float32; };

/// A scalar volume: geometry + typed pixel buffer + modality.
class Image {
  public:
    Image() = default;
    /// Allocates a zero-filled volume; validates the geometry first.
    Image(const ImageGeometry& g, PixelType type, Modality m = Modality::Unknown);
    template <class T>
    Image(const ImageGeometry& g, std::vector<T> pixels, Modality m = Modality::Unknown)
        : m_geometry(g), m_modality(m), m_pixels(std::move(pixels)) {
        g.validate("image");
        if (std::get<std::vector<T>>(m_pixels).size() != g.voxelCount())
            throw Error("image: pixel count does not match dimensions");
    }

    const ImageGeometry& geometry() const { return m_geometry; }
    void setGeometry(const ImageGeometry& g); ///< same dims only
    Modality modality() const { return m_modality; }
    void setModality(Modality m) { m_modality = m; }
    PixelType pixelType() const;
    bool empty() const { return m_geometry.voxelCount() == 0; }

    template <class T> std::span<T> pixels() { return std::get<std::vector<T>>(m_pixels); }
    template <class T> std::span<const T> pixels() const { return std::get<std::vector<T>>(m_pixels); }
    const PixelBuffer& buffer() const { return m_pixels; }
    PixelBuffer& buffer() { return m_pixels; }
    void* data();
    const void* data() const;
    std::size_t byteSize() const { return std::size_t(m_geometry.voxelCount()) * pixelSize(pixelType()); }

    /// Value of voxel (i,j,k) as double; precondition: inside.
    double at(int i, int j, int k) const;
    /// Trilinear sample at a continuous index; `outside` beyond the voxel-centre bounds.
    double sampleIndex(const glm::dvec3& ijk, double outside) const;
    /// Trilinear sample at a patient point (LPS mm).
    double samplePatient(const glm::dvec3& p, double outside) const {
        return sampleIndex(m_geometry.patientToIndex(p), outside);
    }
    /// Min and max voxel value (a full pass over the pixels on each call).
    std::pair<double, double> valueRange() const;

  private:
    ImageGeometry m_geometry;
    Modality m_modality = Modality::Unknown;
    PixelBuffer m_pixels;
};

/// Direction matrix from three column vectors (the patient directions of i, j, k).
inline glm::dmat3 directionFromColumns(const glm::dvec3& i, const glm::dvec3& j, const glm::dvec3& k) {
    return glm::dmat3(i, j, k);
}

} // namespace trephine
