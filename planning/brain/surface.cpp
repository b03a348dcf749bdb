// SPDX-License-Identifier: GPL-2.0-or-later
#include "planning/brain/surface.h"

#include <algorithm>
#include <filesystem>

#include <vtkCellArray.h>
#include <vtkCellTypes.h>
#include <vtkCleanPolyData.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageCast.h>
#include <vtkImageData.h>
#include <vtkImageGaussianSmooth.h>
#include <vtkImageResample.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkQuadricDecimation.h>
#include <vtkTriangleFilter.h>
#include <vtkWindowedSincPolyDataFilter.h>

#include "simulation/common/atomic_file.h"
#include "viewer/core/vtk_image.h"

namespace trephine::brain {

namespace {
/// The mask with a border of empty voxels, so that its surface closes where the mask touches
/// the volume's edge (a brain mask cut by the CT slab).
Image padded(const Image& mask, int p) {
    ImageGeometry g = mask.geometry();
    const ImageGeometry src = g;
    g.dims += 2 * p;
    g.origin = src.indexToPatient(glm::dvec3(-p));
    Image out(g, PixelType::UInt8, Modality::Mask);
    auto o = out.pixels<std::uint8_t>();
    auto in = mask.pixels<std::uint8_t>();
    for (int z = 0; z < src.dims.z; ++z)
        for (int y = 0; y < src.dims.y; ++y)
            for (int x = 0; x < src.dims.x; ++x) o[g.linearIndex(x + p, y + p, z + p)] = in[src.linearIndex(x, y, z)] ? 1 : 0;
    return out;
}
} // namespace

SurfaceMesh maskSurface(const Image& maskIn, double resolutionMm) {
    if (maskIn.pixelType() != PixelType::UInt8) throw Error("surface: expected a uint8 mask");
    const Image mask = padded(maskIn, 3);
    auto img = viewer::toVtkImage(mask);
    auto cast = vtkSmartPointer<vtkImageCast>::New();
    cast->SetInputData(img);
    cast->SetOutputScalarTypeToFloat();
    // Smoothing at the output resolution, then isosurfacing on a grid of that spacing: marching
    // over a grid never folds, where decimating a fine surface can leave self-intersections
    // that TetGen rejects.
    const glm::dvec3 sp = mask.geometry().spacing;
    const double res = std::max(resolutionMm, std::min({sp.x, sp.y, sp.z}));
    auto smooth = vtkSmartPointer<vtkImageGaussianSmooth>::New();
    smooth->SetInputConnection(cast->GetOutputPort());
    smooth->SetStandardDeviations(std::max(0.8, 0.35 * res / sp.x), std::max(0.8, 0.35 * res / sp.y), std::max(0.8, 0.35 * res / sp.z));
    smooth->SetRadiusFactors(2.5, 2.5, 2.5);
    auto resample = vtkSmartPointer<vtkImageResample>::New();
    resample->SetInputConnection(smooth->GetOutputPort());
    resample->SetInterpolationModeToLinear();
    for (int a = 0; a < 3; ++a) resample->SetAxisOutputSpacing(a, res);
    auto iso = vtkSmartPointer<vtkFlyingEdges3D>::New();
    iso->SetInputConnection(resolutionMm > 0 ? resample->GetOutputPort() : smooth->GetOutputPort());
    iso->SetValue(0, 0.5);
    iso->ComputeNormalsOff();
    iso->ComputeGradientsOff();
    auto sinc = vtkSmartPointer<vtkWindowedSincPolyDataFilter>::New();
    sinc->SetInputConnection(iso->GetOutputPort());
    sinc->SetNumberOfIterations(10);
    sinc->SetPassBand(0.1);
    sinc->NormalizeCoordinatesOn();
    sinc->BoundarySmoothingOff();
    sinc->FeatureEdgeSmoothingOff();
    sinc->NonManifoldSmoothingOn();
    auto tri = vtkSmartPointer<vtkTriangleFilter>::New();
    tri->SetInputConnection(sinc->GetOutputPort());
    tri->Update();
    vtkSmartPointer<vtkPolyData> surf = tri->GetOutput();
    if (surf->GetNumberOfPolys() == 0) throw Error("surface: the mask is empty (no isosurface)");
    SurfaceMesh out;
    const ImageGeometry& g = mask.geometry();
    vtkPoints* pts = surf->GetPoints();
    out.points.resize(std::size_t(pts->GetNumberOfPoints()));
    for (vtkIdType i = 0; i < pts->GetNumberOfPoints(); ++i) {
        double p[3];
        pts->GetPoint(i, p);
        // VTK's image frame is index × spacing; the patient frame adds direction and origin.
        out.points[std::size_t(i)] = g.origin + g.direction * glm::dvec3(p[0], p[1], p[2]);
    }
    vtkCellArray* polys = surf->GetPolys();
    polys->InitTraversal();
    vtkIdType npts;
    const vtkIdType* ids;
    while (polys->GetNextCell(npts, ids))
        if (npts == 3) out.triangles.push_back(glm::ivec3(int(ids[0]), int(ids[1]), int(ids[2])));
    return out;
}

} // namespace trephine::brain
