// SPDX-License-Identifier: GPL-2.0-or-later
#include "planning/brain/mesh_vtu.h"

#include <filesystem>

#include <vtkCellData.h>
#include <vtkCellTypes.h>
#include <vtkFloatArray.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "simulation/common/atomic_file.h"
#include "simulation/common/error.h"

namespace trephine::brain {

void writeVtu(const TetMesh& m, const std::string& path) {
    auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
    auto pts = vtkSmartPointer<vtkPoints>::New();
    pts->SetDataTypeToFloat();
    pts->SetNumberOfPoints(vtkIdType(m.positions.size()));
    for (std::size_t i = 0; i < m.positions.size(); ++i) pts->SetPoint(vtkIdType(i), m.positions[i].x, m.positions[i].y, m.positions[i].z);
    grid->SetPoints(pts);
    grid->Allocate(vtkIdType(m.tets.size()));
    for (const glm::ivec4& t : m.tets) {
        const vtkIdType ids[4] = {t.x, t.y, t.z, t.w};
        grid->InsertNextCell(VTK_TETRA, 4, ids);
    }
    if (m.volumeCoords.size() == m.positions.size()) {
        auto vc = vtkSmartPointer<vtkFloatArray>::New();
        vc->SetName("volume_coords");
        vc->SetNumberOfComponents(3);
        vc->SetNumberOfTuples(vtkIdType(m.positions.size()));
        for (std::size_t i = 0; i < m.volumeCoords.size(); ++i)
            vc->SetTuple3(vtkIdType(i), m.volumeCoords[i].x, m.volumeCoords[i].y, m.volumeCoords[i].z);
        grid->GetPointData()->AddArray(vc);
    }
    auto labels = vtkSmartPointer<vtkUnsignedCharArray>::New();
    labels->SetName("label");
    labels->SetNumberOfTuples(vtkIdType(m.tets.size()));
    for (std::size_t t = 0; t < m.tets.size(); ++t) labels->SetValue(vtkIdType(t), m.labels.empty() ? 0 : m.labels[t]);
    grid->GetCellData()->AddArray(labels);
    writeAtomically(path, [&](const std::string& tmp) {
        auto w = vtkSmartPointer<vtkXMLUnstructuredGridWriter>::New();
        w->SetFileName(tmp.c_str());
        w->SetInputData(grid);
        w->SetDataModeToAppended();
        w->SetCompressorTypeToZLib();
        if (!w->Write()) throw Error(path + ": cannot write the VTU file");
    });
}

TetMesh readVtu(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw Error(path + ": file not found");
    auto r = vtkSmartPointer<vtkXMLUnstructuredGridReader>::New();
    if (!r->CanReadFile(path.c_str())) throw Error(path + ": not a VTK XML unstructured grid (.vtu)");
    r->SetFileName(path.c_str());
    r->Update();
    vtkUnstructuredGrid* g = r->GetOutput();
    if (!g || g->GetNumberOfCells() == 0) throw Error(path + ": holds no cells (truncated or corrupt?)");
    TetMesh m;
    m.positions.resize(std::size_t(g->GetNumberOfPoints()));
    for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i) {
        double p[3];
        g->GetPoint(i, p);
        m.positions[std::size_t(i)] = glm::vec3(p[0], p[1], p[2]);
    }
    for (vtkIdType c = 0; c < g->GetNumberOfCells(); ++c) {
        if (g->GetCellType(c) != VTK_TETRA)
            throw Error(path + ": cell " + std::to_string(c) + " is not a tetrahedron (VTK type " + std::to_string(g->GetCellType(c)) + ")");
        vtkIdType n;
        const vtkIdType* ids;
        g->GetCellPoints(c, n, ids);
        if (n != 4) throw Error(path + ": cell " + std::to_string(c) + " is a tetrahedron with " + std::to_string(n) + " points");
        glm::ivec4 t;
        for (int k = 0; k < 4; ++k) {
            if (ids[k] < 0 || ids[k] >= g->GetNumberOfPoints()) throw Error(path + ": cell " + std::to_string(c) + " has an out-of-range index");
            t[k] = int(ids[k]);
        }
        m.tets.push_back(t);
    }
    if (auto* vc = g->GetPointData()->GetArray("volume_coords"); vc && vc->GetNumberOfComponents() == 3) {
        if (vc->GetNumberOfTuples() != g->GetNumberOfPoints())
            throw Error(path + ": volume_coords has " + std::to_string(vc->GetNumberOfTuples()) + " tuples for " +
                        std::to_string(g->GetNumberOfPoints()) + " points");
        m.volumeCoords.resize(m.positions.size());
        for (std::size_t i = 0; i < m.positions.size(); ++i) {
            const double* v = vc->GetTuple3(vtkIdType(i));
            m.volumeCoords[i] = glm::vec3(v[0], v[1], v[2]);
        }
    }
    m.labels.assign(m.tets.size(), 0);
    if (auto* l = g->GetCellData()->GetArray("label")) {
        if (l->GetNumberOfComponents() != 1 || l->GetNumberOfTuples() != g->GetNumberOfCells())
            throw Error(path + ": the label array does not hold one value per cell");
        for (std::size_t t = 0; t < m.tets.size(); ++t) {
            const double v = l->GetTuple1(vtkIdType(t));
            if (!(v >= 0 && v <= 255)) throw Error(path + ": cell " + std::to_string(t) + " has label " + std::to_string(v) + " (0–255 expected)");
            m.labels[t] = std::uint8_t(v);
        }
    }
    m.validate(path);
    m.buildTopology();
    return m;
}

} // namespace trephine::brain
