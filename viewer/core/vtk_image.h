// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// Bridge from trephine::Image to VTK. VTK objects live in the *patient frame* (LPS mm): the
/// vtkImageData is index-aligned (origin 0, our spacing), and the prop carrying it gets the
/// direction and origin as its user matrix, so oblique and flipped scans render correctly with
/// any VTK mapper (VTK 9.1's volume mappers ignore vtkImageData's direction matrix).
#include <vtkSmartPointer.h>

#include "simulation/image/image.h"

class vtkImageData;
class vtkMatrix4x4;

namespace trephine::viewer {

/// Copies the pixels into a new vtkImageData (origin 0, spacing = image spacing).
vtkSmartPointer<vtkImageData> toVtkImage(const Image& image);
/// Copies the voxels of the index box `extent` (x0,x1,y0,y1,z0,z1 inclusive, inside the image)
/// from `image` into `out`, a toVtkImage copy of it, in place and without marking it modified.
void copyVoxels(const Image& image, vtkImageData* out, const int extent[6]);
/// The prop matrix taking the vtkImageData above (index · spacing) to the patient frame.
vtkSmartPointer<vtkMatrix4x4> patientMatrix(const ImageGeometry& g);

} // namespace trephine::viewer
