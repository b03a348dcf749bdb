// SPDX-License-Identifier: GPL-2.0-or-later
#include "simulation/image/image.h"

#include "simulation/common/memory.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace trephine {

glm::dmat4 ImageGeometry::indexToPatientMatrix() const {
    glm::dmat4 m(1.0);
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r)
            m[c][r] = direction[c][r] * spacing[c];
    m[3] = glm::dvec4(origin, 1.0);
    return m;
}

std::pair<glm::dvec3, glm::dvec3> ImageGeometry::patientBounds() const {
    glm::dvec3 lo(std::numeric_limits<double>::max()), hi(std::numeric_limits<double>::lowest());
    for (int c = 0; c < 8; ++c) {
        glm::dvec3 ijk((c & 1) ? dims.x - 1 : 0, (c & 2) ? dims.y - 1 : 0, (c & 4) ? dims.z - 1 : 0);
        glm::dvec3 p = indexToPatient(ijk);
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    return {lo, hi};
}

void ImageGeometry::validate(const std::string& what) const {
    std::ostringstream e;
    for (int a = 0; a < 3; ++a) {
        if (dims[a] <= 0 || dims[a] > kMaxImageDim) {
            e << what << ": dimension " << "xyz"[a] << " = " << dims[a] << " is "
              << (dims[a] <= 0 ? "zero or negative" : "absurd (more than 8192)");
            throw Error(e.str());
        }
        if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a]) || spacing[a] > 1000.0) {
            e << what << ": spacing " << "xyz"[a] << " = " << spacing[a] << " mm is not a positive finite value";
            throw Error(e.str());
        }
        if (!std::isfinite(origin[a])) {
            e << what << ": origin is not finite";
            throw Error(e.str());
        }
    }
    if (voxelCount() > kMaxImageVoxels) {
        e << what << ": " << dims.x << "x" << dims.y << "x" << dims.z << " voxels is absurd (more than 2^31)";
        throw Error(e.str());
    }
    const double det = glm::determinant(direction);
    if (!std::isfinite(det) || std::abs(std::abs(det) - 1.0) > 1e-3) {
        e << what << ": direction matrix is singular or not orthonormal (det = " << det << ")";
        throw Error(e.str());
    }
    const glm::dmat3 g = glm::transpose(direction) * direction;
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r)
            if (std::abs(g[c][r] - (c == r ? 1.0 : 0.0)) > 1e-3) {
                e << what << ": direction matrix is not orthonormal";
                throw Error(e.str());
            }
}

bool ImageGeometry::sameGrid(const ImageGeometry& o, double tol) const {
    if (dims != o.dims) return false;
    for (int a = 0; a < 3; ++a) {
        if (std::abs(spacing[a] - o.spacing[a]) > tol || std::abs(origin[a] - o.origin[a]) > tol) return false;
        for (int b = 0; b < 3; ++b)
            if (std::abs(direction[a][b] - o.direction[a][b]) > tol) return false;
    }
    return true;
}

const char* toString(PixelType t) {
    switch (t) {
    case PixelType::UInt8: return "uint8";
    case PixelType::Int16: return "int16";
    case PixelType::UInt16: return "uint16";
    case PixelType::Int32: return "int32";
    case PixelType::Float32: return "float32";
    }
    return "?";
}

const char* toString(Modality m) {
    switch (m) {
    case Modality::CT: return "CT";
    case Modality::MR: return "MR";
    case Modality::Mask: return "mask";
    case Modality::Unknown: break;
    }
    return "unknown";
}

PixelType pixelTypeFromString(const std::string& s) {
    for (PixelType t : {PixelType::UInt8, PixelType::Int16, PixelType::UInt16, PixelType::Int32, PixelType::Float32})
        if (s == toString(t)) return t;
    throw Error("unsupported pixel type '" + s + "' (supported: uint8, int16, uint16, int32, float32)");
}

Modality modalityFromString(const std::string& s) {
    if (s == "CT") return Modality::CT;
    if (s == "MR" || s == "MRI") return Modality::MR;
    if (s == "mask") return Modality::Mask;
    return Modality::Unknown;
}

std::size_t pixelSize(PixelType t) {
    switch (t) {
    case PixelType::UInt8: return 1;
    case PixelType::Int16:
    case PixelType::UInt16: return 2;
    case PixelType::Int32:
    case PixelType::Float32: return 4;
    }
    return 0;
}

Image::Image(const ImageGeometry& g, PixelType type, Modality m) : m_geometry(g), m_modality(m) {
    g.validate("image");
    const std::size_t n = g.voxelCount();
    {
        static const std::size_t bytesPer[] = {1, 2, 2, 4, 4}; // UInt8, Int16, UInt16, Int32, Float32
        const std::size_t b = n * bytesPer[std::size_t(type)];
        checkAllocation(b, "a " + std::to_string(g.dims.x) + "×" + std::to_string(g.dims.y) + "×" + std::to_string(g.dims.z) +
                               " volume of " + std::string(toString(type)));
    }
    switch (type) {
    case PixelType::UInt8: m_pixels = std::vector<std::uint8_t>(n); break;
    case PixelType::Int16: m_pixels = std::vector<std::int16_t>(n); break;
    case PixelType::UInt16: m_pixels = std::vector<std::uint16_t>(n); break;
    case PixelType::Int32: m_pixels = std::vector<std::int32_t>(n); break;
    case PixelType::Float32: m_pixels = std::vector<float>(n); break;
    }
}

void Image::setGeometry(const ImageGeometry& g) {
    if (g.dims != m_geometry.dims) throw Error("image: setGeometry cannot change dimensions");
    g.validate("image");
    m_geometry = g;
}

PixelType Image::pixelType() const {
    return std::visit([](const auto& v) { return PixelTypeOf<typename std::decay_t<decltype(v)>::value_type>::value; },
                      m_pixels);
}

void* Image::data() {
    return std::visit([](auto& v) -> void* { return v.data(); }, m_pixels);
}
const void* Image::data() const {
    return std::visit([](const auto& v) -> const void* { return v.data(); }, m_pixels);
}

double Image::at(int i, int j, int k) const {
    const std::size_t idx = m_geometry.linearIndex(i, j, k);
    return std::visit([idx](const auto& v) { return double(v[idx]); }, m_pixels);
}

double Image::sampleIndex(const glm::dvec3& ijk, double outside) const {
    const glm::ivec3 d = m_geometry.dims;
    constexpr double eps = 1e-9;
    for (int a = 0; a < 3; ++a)
        if (!(ijk[a] >= -eps && ijk[a] <= d[a] - 1 + eps)) return outside;
    return std::visit(
        [&](const auto& v) {
            glm::dvec3 c = glm::clamp(ijk, glm::dvec3(0.0), glm::dvec3(d - 1));
            glm::ivec3 i0 = glm::min(glm::ivec3(glm::floor(c)), glm::max(d - 2, glm::ivec3(0)));
            glm::dvec3 f = c - glm::dvec3(i0);
            glm::ivec3 i1 = glm::min(i0 + 1, d - 1);
            auto val = [&](int x, int y, int z) { return double(v[m_geometry.linearIndex(x, y, z)]); };
            const double c00 = val(i0.x, i0.y, i0.z) * (1 - f.x) + val(i1.x, i0.y, i0.z) * f.x;
            const double c10 = val(i0.x, i1.y, i0.z) * (1 - f.x) + val(i1.x, i1.y, i0.z) * f.x;
            const double c01 = val(i0.x, i0.y, i1.z) * (1 - f.x) + val(i1.x, i0.y, i1.z) * f.x;
            const double c11 = val(i0.x, i1.y, i1.z) * (1 - f.x) + val(i1.x, i1.y, i1.z) * f.x;
            const double c0 = c00 * (1 - f.y) + c10 * f.y;
            const double c1 = c01 * (1 - f.y) + c11 * f.y;
            return c0 * (1 - f.z) + c1 * f.z;
        },
        m_pixels);
}

std::pair<double, double> Image::valueRange() const {
    return std::visit(
        [](const auto& v) -> std::pair<double, double> {
            if (v.empty()) return {0.0, 0.0};
            auto [lo, hi] = std::minmax_element(v.begin(), v.end());
            return {double(*lo), double(*hi)};
        },
        m_pixels);
}

} // namespace trephine
