// SPDX-License-Identifier: GPL-2.0-or-later
#include "stylefx/render/style_preview.h"

#include <algorithm>
#include <chrono>

#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkVolume.h>

#include "stylefx/render/packed_styles.h"
#include "stylefx/render/styled_render.h"
#include "viewer/core/rigid_study.h"
#include "viewer/core/vtk_image.h"

namespace trephine::stylefx {

struct StylePreview::Impl {
    viewer::rigid::Scene scene;
    vtkSmartPointer<vtkImageData> image;
    explicit Impl(int size) : scene(size, size) {}
};

StylePreview::StylePreview(const Image& ct, int size, double sampleDistanceMm) : m_size(size), m_step(sampleDistanceMm) {
    if (size < 16 || size > 4096) throw Error("style preview: size " + std::to_string(size) + " is out of range (16..4096)");
    if (!viewer::haveOffscreenGL()) throw Error("style preview: " + viewer::noOffscreenGLReason());
    m_impl = std::make_unique<Impl>(size);
    viewer::rigid::Scene& s = m_impl->scene;
    m_impl->image = viewer::toVtkImage(ct);
    s.setInput(m_impl->image);
    s.volume()->SetUserMatrix(viewer::patientMatrix(ct.geometry()));
    s.setComposite("CT-Bone");
    s.setSampleDistance(sampleDistanceMm);
    const StyledCamera cam = frontCamera(ct);
    s.lookAt({cam.eye.x, cam.eye.y, cam.eye.z}, {cam.focal.x, cam.focal.y, cam.focal.z}, {cam.up.x, cam.up.y, cam.up.z});
    s.mapper()->StyleRenderingOn();
}

StylePreview::~StylePreview() = default;

viewer::RgbImage StylePreview::render(const StyleLibrary& lib, bool interactive) {
    const auto t0 = std::chrono::steady_clock::now();
    viewer::rigid::Scene& s = m_impl->scene;
    s.mapper()->SetStyleLibrary(pack(lib, lib.ct));
    s.setSampleDistance(interactive ? 2.0 * m_step : m_step);
    const viewer::rigid::Frame f = s.render(0);
    viewer::RgbImage out;
    out.width = f.width;
    out.height = f.height;
    out.rgb.resize(f.rgb.size());
    // The frame's rows are bottom-up; the image's top-down.
    for (int y = 0; y < f.height; ++y)
        for (int x = 0; x < f.width * 3; ++x) {
            const float v = f.rgb[std::size_t(f.height - 1 - y) * std::size_t(f.width) * 3 + std::size_t(x)];
            out.rgb[std::size_t(y) * std::size_t(f.width) * 3 + std::size_t(x)] = std::uint8_t(std::clamp(v, 0.0f, 1.0f) * 255.0f + 0.5f);
        }
    m_lastMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

} // namespace trephine::stylefx
