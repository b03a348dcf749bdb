// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/tool_model.h"

#include <cmath>
#include <functional>

#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

namespace trephine::viewer {


namespace {

/// A surface of revolution about z: profile (radius, z) from bottom to top, `seg` around.
void revolve(const std::vector<std::pair<double, double>>& profile, int seg, vtkPoints* pts, vtkFloatArray* normals,
             vtkCellArray* polys) {
    const vtkIdType base = pts->GetNumberOfPoints();
    const int n = int(profile.size());
    for (int i = 0; i < n; ++i) {
        // Profile normal from the neighbouring points (outward).
        const auto& a = profile[std::size_t(std::max(0, i - 1))];
        const auto& b = profile[std::size_t(std::min(n - 1, i + 1))];
        double nr = b.second - a.second, nz = -(b.first - a.first);
        const double len = std::hypot(nr, nz);
        if (len > 0) nr /= len, nz /= len;
        for (int j = 0; j < seg; ++j) {
            const double ph = 2.0 * M_PI * j / seg;
            pts->InsertNextPoint(profile[std::size_t(i)].first * std::cos(ph), profile[std::size_t(i)].first * std::sin(ph),
                                 profile[std::size_t(i)].second);
            normals->InsertNextTuple3(nr * std::cos(ph), nr * std::sin(ph), nz);
        }
    }
    for (int i = 0; i + 1 < n; ++i)
        for (int j = 0; j < seg; ++j) {
            const vtkIdType a = base + i * seg + j, b = base + i * seg + (j + 1) % seg;
            const vtkIdType t1[3] = {a, b, b + seg}, t2[3] = {a, b + seg, a + seg};
            polys->InsertNextCell(3, t1);
            polys->InsertNextCell(3, t2);
        }
}

} // namespace

vtkSmartPointer<vtkPolyData> drillPolyData(const BurrSpec& burr, int segments) {
    const double r = 0.5 * burr.diameterMm;
    const double shaft = std::min(1.2, 0.45 * r + 0.4);
    std::vector<std::pair<double, double>> head;
    switch (burr.shape) {
    case BurrShape::Round:
        for (int i = 0; i <= 16; ++i) { // from the tip over the sphere until it meets the shaft
            const double th = M_PI * i / 16, rr = r * std::sin(th), z = r * (1 - std::cos(th));
            if (th > 0.5 * M_PI && rr <= shaft) {
                head.emplace_back(shaft, z);
                break;
            }
            head.emplace_back(rr, z);
        }
        break;
    case BurrShape::Acorn:
        for (int i = 0; i <= 16; ++i) { // a blunt cone rounding into a short cylinder
            const double t = double(i) / 16;
            head.emplace_back(r * std::sin(0.5 * M_PI * std::min(1.0, 1.4 * t)), 1.6 * r * t);
        }
        head.emplace_back(shaft, 1.6 * r);
        break;
    case BurrShape::Cylinder:
        for (int i = 0; i <= 6; ++i) { // rounded end, then straight flutes
            const double th = 0.5 * M_PI * i / 6;
            head.emplace_back(r * std::sin(th), 0.35 * r * (1 - std::cos(th)));
        }
        head.emplace_back(r, 2.5 * r);
        head.emplace_back(shaft, 2.5 * r);
        break;
    }
    // Shaft up to 45 mm, then the handpiece (a tapered cylinder) to 140 mm, closed at the top.
    std::vector<std::pair<double, double>> body = head;
    body.emplace_back(shaft, 45.0);
    body.emplace_back(4.5, 50.0);
    body.emplace_back(6.5, 70.0);
    body.emplace_back(7.0, 140.0);
    body.emplace_back(0.0, 140.0);
    auto pts = vtkSmartPointer<vtkPoints>::New();
    auto normals = vtkSmartPointer<vtkFloatArray>::New();
    normals->SetNumberOfComponents(3);
    normals->SetName("Normals");
    auto polys = vtkSmartPointer<vtkCellArray>::New();
    revolve(body, segments, pts, normals, polys);
    auto pd = vtkSmartPointer<vtkPolyData>::New();
    pd->SetPoints(pts);
    pd->SetPolys(polys);
    pd->GetPointData()->SetNormals(normals);
    return pd;
}

} // namespace trephine::viewer
