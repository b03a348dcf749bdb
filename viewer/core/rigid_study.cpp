// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/rigid_study.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <vtkCamera.h>
#include <vtkColorTransferFunction.h>
#include <vtkContourValues.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkLight.h>
#include <vtkOpenGLShaderProperty.h>
#include <vtkPiecewiseFunction.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkVolume.h>
#include <vtkVolumeProperty.h>
#include <vtkPNGWriter.h>

#include "simulation/common/error.h"

#include "viewer/core/offscreen.h"
#include "viewer/core/volume_preset.h"

namespace trephine::viewer::rigid {

namespace {

vtkSmartPointer<vtkImageData> shortVolume(int nx, int ny, int nz) {
    auto im = vtkSmartPointer<vtkImageData>::New();
    im->SetDimensions(nx, ny, nz);
    im->SetSpacing(1, 1, 1);
    im->SetOrigin(0, 0, 0);
    im->AllocateScalars(VTK_SHORT, 1);
    return im;
}

short clampShort(double v) { return short(std::lround(std::clamp(v, -1000.0, 3000.0))); }

bool inMenger(int x, int y, int z) {
    for (; x > 0 || y > 0 || z > 0; x /= 3, y /= 3, z /= 3)
        if ((x % 3 == 1) + (y % 3 == 1) + (z % 3 == 1) >= 2) return false;
    return true;
}

void boxBlur(std::vector<float>& v, int n) {
    std::vector<float> t(v.size());
    const auto at = [n](int x, int y, int z) { return (std::size_t(z) * n + std::size_t(y)) * n + std::size_t(x); };
    for (int axis = 0; axis < 3; ++axis) {
        for (int z = 0; z < n; ++z)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) {
                    float s = 0;
                    int c = 0;
                    for (int d = -1; d <= 1; ++d) {
                        int p[3] = {x, y, z};
                        p[axis] += d;
                        if (p[axis] < 0 || p[axis] >= n) continue;
                        s += v[at(p[0], p[1], p[2])];
                        ++c;
                    }
                    t[at(x, y, z)] = s / float(c);
                }
        v.swap(t);
    }
}

} // namespace

vtkSmartPointer<vtkImageData> sphereVolume(int n, double radius, const std::array<double, 3>& c, double ripple) {
    auto im = shortVolume(n, n, n);
    auto* p = static_cast<short*>(im->GetScalarPointer());
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const double r = std::sqrt((x - c[0]) * (x - c[0]) + (y - c[1]) * (y - c[1]) + (z - c[2]) * (z - c[2]));
                const double k = 1.0 + ripple * std::sin(0.9 * x + 0.6 * y + 0.4 * z);
                *p++ = clampShort(400.0 + 100.0 * (radius - r) * k);
            }
    return im;
}

vtkSmartPointer<vtkImageData> slabVolume(int nxy, int nz, double top) {
    auto im = shortVolume(nxy, nxy, nz);
    auto* p = static_cast<short*>(im->GetScalarPointer());
    for (int z = 0; z < nz; ++z)
        for (int i = 0; i < nxy * nxy; ++i) *p++ = clampShort(400.0 + 100.0 * (top - z));
    return im;
}

vtkSmartPointer<vtkImageData> mengerVolume(int level, int cell) {
    int side = 1;
    for (int i = 0; i < level; ++i) side *= 3;
    const int margin = 2 * cell, n = side * cell + 2 * margin;
    std::vector<float> v(std::size_t(n) * n * n, -1000.0f);
    for (int z = margin; z < n - margin; ++z)
        for (int y = margin; y < n - margin; ++y)
            for (int x = margin; x < n - margin; ++x)
                if (inMenger((x - margin) / cell, (y - margin) / cell, (z - margin) / cell))
                    v[(std::size_t(z) * n + std::size_t(y)) * n + std::size_t(x)] = 1000.0f;
    boxBlur(v, n);
    boxBlur(v, n);
    auto im = shortVolume(n, n, n);
    auto* p = static_cast<short*>(im->GetScalarPointer());
    for (float f : v) *p++ = short(std::lround(f));
    return im;
}

Scene::Scene(int width, int height) {
    const vtkSmartPointer<vtkRenderWindow> window = newOffscreenWindow(width, height);
    m_window = window;
    m_window->Register(nullptr); // held until the destructor's Delete()
    m_renderer = vtkRenderer::New();
    m_renderer->SetBackground(0, 0, 0);
    m_window->AddRenderer(m_renderer);
    // One directional scene light from the upper left front: VTK's shading and our shadows
    // use the same light.
    auto light = vtkSmartPointer<vtkLight>::New();
    light->SetLightTypeToSceneLight();
    light->SetPositional(false);
    light->SetPosition(-0.5, -1.0, 1.0);
    light->SetFocalPoint(0, 0, 0);
    light->SetAmbientColor(1, 1, 1); // VTK's volume shading takes ambient from the light
    m_renderer->AddLight(light);
    m_property = vtkVolumeProperty::New();
    m_property->SetInterpolationTypeToLinear();
    m_property->ShadeOn();
    m_property->SetAmbient(0.2);
    m_property->SetDiffuse(0.8);
    m_property->SetSpecular(0.2);
    m_property->SetSpecularPower(20);
    m_volume = vtkVolume::New();
    m_volume->SetProperty(m_property);
    m_ours = RigidVolumeMapper::New();
    m_ours->SetAutoAdjustSampleDistances(false);
    m_stock = vtkSmartPointer<vtkOpenGLGPUVolumeRayCastMapper>::New();
    m_stock->SetAutoAdjustSampleDistances(false);
    m_volume->SetMapper(m_ours);
    m_oursShader = m_volume->GetShaderProperty();
    m_stockShader = vtkSmartPointer<vtkOpenGLShaderProperty>::New();
    m_renderer->AddVolume(m_volume);
}

Scene::~Scene() {
    m_renderer->RemoveAllViewProps();
    m_volume->Delete();
    m_ours->Delete();
    m_property->Delete();
    m_renderer->Delete();
    m_window->Delete();
}

void Scene::useStockMapper(bool stock) {
    // Both mappers get the blend mode, sample distance and input from the setters: just swap.
    m_volume->SetMapper(stock ? static_cast<vtkGPUVolumeRayCastMapper*>(m_stock) : m_ours);
    m_volume->SetShaderProperty(stock ? m_stockShader : m_oursShader);
}

void Scene::setInput(vtkImageData* image) {
    m_ours->SetInputData(image);
    m_stock->SetInputData(image);
}

void Scene::setIsosurfaces(const std::vector<double>& values, const std::vector<std::array<double, 3>>& colours) {
    m_ours->SetBlendModeToIsoSurface();
    m_stock->SetBlendModeToIsoSurface();
    m_property->GetIsoSurfaceValues()->SetNumberOfContours(int(values.size()));
    auto op = vtkSmartPointer<vtkPiecewiseFunction>::New();
    auto col = vtkSmartPointer<vtkColorTransferFunction>::New();
    op->AddPoint(-1024, 1.0);
    op->AddPoint(3071, 1.0);
    for (std::size_t i = 0; i < values.size(); ++i) {
        m_property->GetIsoSurfaceValues()->SetValue(int(i), values[i]);
        col->AddRGBPoint(values[i], colours[i][0], colours[i][1], colours[i][2]);
    }
    m_property->SetScalarOpacity(op);
    m_property->SetColor(col);
    // The same shading whatever ran before (setComposite applies a preset's).
    m_property->SetAmbient(0.2);
    m_property->SetDiffuse(0.8);
    m_property->SetSpecular(0.2);
    m_property->SetSpecularPower(20);
    m_property->DisableGradientOpacityOn();
}

void Scene::setComposite(const std::string& presetName) {
    m_ours->SetBlendModeToComposite();
    m_stock->SetBlendModeToComposite();
    applyPreset(builtinPreset(presetName), m_property);
    m_property->DisableGradientOpacityOff();
}

void Scene::setSampleDistance(double mm) {
    m_ours->SetSampleDistance(float(mm));
    m_stock->SetSampleDistance(float(mm));
}

void Scene::lookAt(const std::array<double, 3>& eye, const std::array<double, 3>& focal,
                   const std::array<double, 3>& up) {
    vtkCamera* cam = m_renderer->GetActiveCamera();
    cam->SetPosition(eye.data());
    cam->SetFocalPoint(focal.data());
    cam->SetViewUp(up.data());
    cam->SetViewAngle(30);
    m_renderer->ResetCameraClippingRange();
}

Frame Scene::render(int timed) {
    m_renderer->ResetCameraClippingRange();
    m_window->Render();
    m_window->WaitForCompletion();
    std::vector<double> ms;
    for (int i = 0; i < timed; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        m_window->Render();
        m_window->WaitForCompletion();
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    Frame f;
    const int* size = m_window->GetSize();
    f.width = size[0];
    f.height = size[1];
    f.ms = ms.empty() ? 0.0 : ms[ms.size() / 2];
    auto rgba = vtkSmartPointer<vtkFloatArray>::New();
    m_window->GetRGBAPixelData(0, 0, f.width - 1, f.height - 1, 0, rgba);
    auto z = vtkSmartPointer<vtkFloatArray>::New();
    m_window->GetZbufferData(0, 0, f.width - 1, f.height - 1, z);
    const std::size_t n = std::size_t(f.width) * std::size_t(f.height);
    f.rgb.resize(3 * n);
    f.depth.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        for (int c = 0; c < 3; ++c) f.rgb[3 * i + std::size_t(c)] = rgba->GetValue(vtkIdType(4 * i) + c);
        f.depth[i] = z->GetValue(vtkIdType(i));
    }
    return f;
}

Frame frameOf(const tetray::Image& img) {
    Frame f;
    f.width = img.width;
    f.height = img.height;
    f.rgb.resize(std::size_t(3) * img.rgba.size());
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const glm::vec4 c = img.rgba[std::size_t(img.height - 1 - y) * std::size_t(img.width) + std::size_t(x)];
            for (int k = 0; k < 3; ++k)
                f.rgb[3 * (std::size_t(y) * std::size_t(img.width) + std::size_t(x)) + std::size_t(k)] = std::clamp(c[k], 0.0f, 1.0f);
        }
    return f;
}

void writePng(const Frame& f, const std::string& path) {
    auto im = vtkSmartPointer<vtkImageData>::New();
    im->SetDimensions(f.width, f.height, 1);
    im->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
    auto* p = static_cast<unsigned char*>(im->GetScalarPointer());
    for (float v : f.rgb) *p++ = static_cast<unsigned char>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
    auto w = vtkSmartPointer<vtkPNGWriter>::New();
    w->SetFileName(path.c_str());
    w->SetInputData(im);
    w->Write();
    if (w->GetErrorCode() != 0) throw Error("cannot write PNG " + path);
}

double psnr(const Frame& a, const Frame& b) {
    if (a.rgb.size() != b.rgb.size() || a.rgb.empty()) return 0.0;
    double se = 0;
    for (std::size_t i = 0; i < a.rgb.size(); ++i) {
        const double d = double(a.rgb[i]) - double(b.rgb[i]);
        se += d * d;
    }
    const double mse = se / double(a.rgb.size());
    return mse > 0 ? 10.0 * std::log10(1.0 / mse) : std::numeric_limits<double>::infinity();
}

double woodgrain(const Frame& f) {
    const int w = f.width, h = f.height;
    std::vector<double> lum(std::size_t(w) * std::size_t(h));
    for (std::size_t i = 0; i < lum.size(); ++i)
        lum[i] = 0.299 * f.rgb[3 * i] + 0.587 * f.rgb[3 * i + 1] + 0.114 * f.rgb[3 * i + 2];
    double sum = 0;
    long long count = 0;
    for (int y = 3; y < h - 3; ++y)
        for (int x = 3; x < w - 3; ++x) {
            bool surface = true;
            for (int dy = -3; dy <= 3 && surface; ++dy)
                for (int dx = -3; dx <= 3; ++dx)
                    if (lum[std::size_t(y + dy) * std::size_t(w) + std::size_t(x + dx)] < 0.01) {
                        surface = false;
                        break;
                    }
            if (!surface) continue;
            double blur = 0;
            for (int dy = -2; dy <= 2; ++dy)
                for (int dx = -2; dx <= 2; ++dx) blur += lum[std::size_t(y + dy) * std::size_t(w) + std::size_t(x + dx)];
            const double d = lum[std::size_t(y) * std::size_t(w) + std::size_t(x)] - blur / 25.0;
            sum += d * d;
            ++count;
        }
    return count ? 1e4 * sum / double(count) : 0.0;
}

double sliceLockedEnergy(const Frame& f, vtkRenderer* ren, double sliceSpacing, double* total) {
    if (!(sliceSpacing > 0)) throw Error("sliceLockedEnergy: slice spacing " + std::to_string(sliceSpacing) + " is not positive");
    const int w = f.width, h = f.height, r = 5;
    std::vector<double> lum(std::size_t(w) * std::size_t(h));
    for (std::size_t i = 0; i < lum.size(); ++i)
        lum[i] = 0.299 * f.rgb[3 * i] + 0.587 * f.rgb[3 * i + 1] + 0.114 * f.rgb[3 * i + 2];
    // Box sums by a summed-area table.
    std::vector<double> sat(std::size_t(w + 1) * std::size_t(h + 1), 0.0);
    std::vector<int> hits(std::size_t(w + 1) * std::size_t(h + 1), 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t i = std::size_t(y + 1) * std::size_t(w + 1) + std::size_t(x + 1);
            const std::size_t p = std::size_t(y) * std::size_t(w) + std::size_t(x);
            sat[i] = lum[p] + sat[i - 1] + sat[i - std::size_t(w + 1)] - sat[i - std::size_t(w + 1) - 1];
            hits[i] = (f.depth[p] < 1.0f ? 1 : 0) + hits[i - 1] + hits[i - std::size_t(w + 1)] - hits[i - std::size_t(w + 1) - 1];
        }
    const auto box = [&](const auto& t, int x0, int y0, int x1, int y1) { // inclusive pixel box
        const std::size_t W = std::size_t(w + 1);
        return t[std::size_t(y1 + 1) * W + std::size_t(x1 + 1)] - t[std::size_t(y0) * W + std::size_t(x1 + 1)] -
               t[std::size_t(y1 + 1) * W + std::size_t(x0)] + t[std::size_t(y0) * W + std::size_t(x0)];
    };
    constexpr int kBins = 12;
    double binSum[kBins] = {}, all = 0;
    long long binCount[kBins] = {}, n = 0;
    const int side = 2 * r + 1;
    for (int y = r; y < h - r; ++y)
        for (int x = r; x < w - r; ++x) {
            if (box(hits, x - r, y - r, x + r, y + r) != side * side) continue; // the whole window on the surface
            const std::size_t p = std::size_t(y) * std::size_t(w) + std::size_t(x);
            const double d = lum[p] - box(sat, x - r, y - r, x + r, y + r) / double(side * side);
            ren->SetDisplayPoint(x + 0.5, y + 0.5, f.depth[p]);
            ren->DisplayToWorld();
            const double* wp = ren->GetWorldPoint();
            const double z = wp[2] / wp[3];
            double phase = z / sliceSpacing - std::floor(z / sliceSpacing);
            const int b = std::clamp(int(phase * kBins), 0, kBins - 1);
            binSum[b] += d;
            ++binCount[b];
            all += d * d;
            ++n;
        }
    if (total) *total = n ? 1e4 * all / double(n) : 0.0;
    if (!n) return 0.0;
    double locked = 0;
    for (int b = 0; b < kBins; ++b)
        if (binCount[b]) {
            const double m = binSum[b] / double(binCount[b]);
            locked += double(binCount[b]) * m * m;
        }
    return 1e4 * locked / double(n);
}

} // namespace trephine::viewer::rigid
