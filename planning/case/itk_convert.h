// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
/// @file
/// trephine::Image → itk::Image (geometry and pixels, converting the pixel type). For the two
/// translation units that use ITK's templates (case/itk_io.cpp, brain/registration.cpp) only.
#include <itkImage.h>

#include "simulation/image/image.h"

namespace trephine {

template <class ItkImage> typename ItkImage::Pointer toItkImage(const Image& im) {
    const ImageGeometry& g = im.geometry();
    auto out = ItkImage::New();
    typename ItkImage::RegionType region;
    typename ItkImage::SizeType size;
    for (unsigned a = 0; a < 3; ++a) size[a] = itk::SizeValueType(g.dims[int(a)]);
    region.SetSize(size);
    out->SetRegions(region);
    typename ItkImage::SpacingType sp;
    typename ItkImage::PointType o;
    typename ItkImage::DirectionType d;
    for (unsigned a = 0; a < 3; ++a) {
        sp[a] = g.spacing[int(a)];
        o[a] = g.origin[int(a)];
        for (unsigned r = 0; r < 3; ++r) d[r][a] = g.direction[int(a)][int(r)];
    }
    out->SetSpacing(sp);
    out->SetOrigin(o);
    out->SetDirection(d);
    out->Allocate();
    using P = typename ItkImage::PixelType;
    P* dst = out->GetBufferPointer();
    std::visit([&](const auto& v) {
        for (std::size_t i = 0; i < v.size(); ++i) dst[i] = P(v[i]);
    }, im.buffer());
    return out;
}

} // namespace trephine
