// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/vtk_image.h"

#include <cstring>

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkDataArray.h>
#include <vtkPointData.h>
#include <vtkType.h>

namespace trephine::viewer {

namespace {
int vtkType(PixelType t) {
    switch (t) {
    case PixelType::UInt8: return VTK_UNSIGNED_CHAR;
    case PixelType::Int16: return VTK_SHORT;
    case PixelType::UInt16: return VTK_UNSIGNED_SHORT;
    case PixelType::Int32: return VTK_INT;
    case PixelType::Float32: return VTK_FLOAT;
    }
    return VTK_VOID;
}
} // namespace

vtkSmartPointer<vtkImageData> toVtkImage(const Image& image) {
    const ImageGeometry& g = image.geometry();
    auto out = vtkSmartPointer<vtkImageData>::New();
    out->SetDimensions(g.dims.x, g.dims.y, g.dims.z);
    out->SetSpacing(g.spacing.x, g.spacing.y, g.spacing.z);
    out->SetOrigin(0, 0, 0);
    out->AllocateScalars(vtkType(image.pixelType()), 1);
    std::memcpy(out->GetScalarPointer(), image.data(), image.byteSize());
    out->GetPointData()->GetScalars()->SetName("scalars");
    return out;
}

void copyVoxels(const Image& image, vtkImageData* out, const int e[6]) {
    const ImageGeometry& g = image.geometry();
    const std::size_t voxel = image.byteSize() / (std::size_t(g.dims.x) * g.dims.y * g.dims.z);
    const auto* src = static_cast<const unsigned char*>(image.data());
    auto* dst = static_cast<unsigned char*>(out->GetScalarPointer());
    const std::size_t row = std::size_t(e[1] - e[0] + 1) * voxel;
    for (int z = e[4]; z <= e[5]; ++z)
        for (int y = e[2]; y <= e[3]; ++y) {
            const std::size_t off = ((std::size_t(z) * g.dims.y + std::size_t(y)) * g.dims.x + std::size_t(e[0])) * voxel;
            std::memcpy(dst + off, src + off, row);
        }
}

vtkSmartPointer<vtkMatrix4x4> patientMatrix(const ImageGeometry& g) {
    auto m = vtkSmartPointer<vtkMatrix4x4>::New();
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m->SetElement(r, c, g.direction[c][r]);
        m->SetElement(r, 3, g.origin[r]);
    }
    return m;
}

} // namespace trephine::viewer
