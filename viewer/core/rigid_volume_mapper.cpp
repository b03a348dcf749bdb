// SPDX-License-Identifier: GPL-2.0-or-later
#include "viewer/core/rigid_volume_mapper.h"

#include "simulation/image/min_max_bricks.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <vtk_glew.h>

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkContourValues.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkLight.h>
#include <vtkLightCollection.h>
#include <vtkMatrix3x3.h>
#include <vtkMatrix4x4.h>
#include <vtkObjectFactory.h>
#include <vtkOpenGLFramebufferObject.h>
#include <vtkOpenGLRenderUtilities.h>
#include <vtkOpenGLRenderWindow.h>
#include <vtkOpenGLShaderCache.h>
#include <vtkOpenGLState.h>
#include <vtkOpenGLVertexArrayObject.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkRenderer.h>
#include <vtkShaderProgram.h>
#include <vtkShaderProperty.h>
#include <vtkTemplateAliasMacro.h>
#include <vtkTextureObject.h>
#include <vtkUniforms.h>
#include <vtkVolume.h>
#include <vtkVolumeInputHelper.h>
#include <vtkVolumeProperty.h>
#include <vtkVolumeTexture.h>

#include <glm/gtc/matrix_inverse.hpp>

#include "resources/resources.h"
#include "simulation/common/error.h"

namespace trephine::viewer {

vtkStandardNewMacro(RigidVolumeMapper);

namespace {

std::string shaderSnippet(const char* name) {
    const auto text = resources::find(std::string("shaders/") + name);
    if (!text) throw std::runtime_error(std::string("RigidVolumeMapper: shader snippet missing: ") + name);
    return std::string(*text);
}

void replaceAll(std::string& s, const std::string& from, const std::string& to) {
    for (std::size_t pos = 0; (pos = s.find(from, pos)) != std::string::npos; pos += to.size())
        s.replace(pos, from.size(), to);
}

// The tags we replace; each keeps the tag after our code (so VTK's own code still goes there)
// except CustomUniforms::Dec (our declarations replace VTK's) and Shading::Impl (ours replaces
// VTK's shading where we take it over).
constexpr const char* kTagUniforms = "//VTK::CustomUniforms::Dec";
constexpr const char* kTagFunctions = "//VTK::Picking::Dec";
constexpr const char* kTagJitter = "//VTK::Cropping::Init";
constexpr const char* kTagDepthInit = "//VTK::RenderToImage::Init";
constexpr const char* kTagShading = "//VTK::Shading::Impl";
constexpr const char* kTagDepthExit = "//VTK::DepthPass::Exit";
constexpr const char* kTagShadingExit = "//VTK::Shading::Exit";

bool singleComponent(vtkImageData* image) {
    if (!image) return false;
    vtkDataArray* s = image->GetPointData() ? image->GetPointData()->GetScalars() : nullptr;
    return s && s->GetNumberOfComponents() == 1;
}

// Light direction (travel direction, world) for the shadows.
std::array<double, 3> shadowDirection(vtkRenderer* ren, vtkLight* chosen) {
    vtkLight* light = chosen;
    if (!light) {
        vtkLightCollection* lights = ren->GetLights();
        vtkCollectionSimpleIterator it;
        lights->InitTraversal(it);
        while (vtkLight* l = lights->GetNextLight(it)) {
            if (l->GetSwitch() && !l->LightTypeIsHeadlight()) {
                light = l;
                break;
            }
        }
    }
    std::array<double, 3> d{};
    if (light) {
        double p[3], f[3];
        light->GetTransformedPosition(p);
        light->GetTransformedFocalPoint(f);
        d = {f[0] - p[0], f[1] - p[1], f[2] - p[2]};
    } else {
        // From the camera's upper left.
        vtkCamera* cam = ren->GetActiveCamera();
        double fwd[3], up[3], right[3];
        cam->GetDirectionOfProjection(fwd);
        cam->GetViewUp(up);
        right[0] = fwd[1] * up[2] - fwd[2] * up[1];
        right[1] = fwd[2] * up[0] - fwd[0] * up[2];
        right[2] = fwd[0] * up[1] - fwd[1] * up[0];
        for (int i = 0; i < 3; ++i) d[std::size_t(i)] = fwd[i] - 0.7 * up[i] + 0.5 * right[i];
    }
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (!(n > 0)) return {0, 0, -1};
    return {d[0] / n, d[1] / n, d[2] / n};
}

constexpr const char* kShadowVs = "//VTK::System::Dec\n"
                                  "in vec4 vertexMC;\n"
                                  "uniform mat4 MCDCMatrix;\n"
                                  "void main() { gl_Position = MCDCMatrix * vertexMC; }\n";
constexpr const char* kShadowFs = "//VTK::System::Dec\n"
                                  "//VTK::Output::Dec\n"
                                  "void main() { gl_FragData[0] = vec4(1.0); }\n";

} // namespace

RigidVolumeMapper::RigidVolumeMapper() = default;
RigidVolumeMapper::~RigidVolumeMapper() = default;

void RigidVolumeMapper::PrintSelf(ostream& os, vtkIndent indent) {
    Superclass::PrintSelf(os, indent);
    os << indent << "Refinement: " << Refinement << " (" << RefinementIterations << " iterations)\n"
       << indent << "ExactCrossings: " << ExactCrossings << " (whole-ray brick traversal " << BrickTraversal << ")\n"
       << indent << "Jitter: " << Jitter << "\n"
       << indent << "WriteDepth: " << WriteDepth << "\n"
       << indent << "ShadowMode: " << ShadowMode << " (soft offset " << SoftShadowOffset << " texels, strength "
       << ShadowStrength << ", " << ShadowCasters.size() << " casters, " << ShadowMapResolution << "^2)\n"
       << indent << "StyleRendering: " << StyleRendering << " (" << (StyleLibrary ? StyleLibrary->count : 0) << " styles, maps "
       << (StyleLibrary ? StyleLibrary->mapSize : 0) << "^2)\n";
}

void RigidVolumeMapper::AddShadowCaster(vtkActor* actor) {
    if (!actor) return;
    if (std::find(ShadowCasters.begin(), ShadowCasters.end(), actor) == ShadowCasters.end()) {
        ShadowCasters.emplace_back(actor);
        Modified();
    }
}

void RigidVolumeMapper::RemoveShadowCaster(vtkActor* actor) {
    const auto it = std::find(ShadowCasters.begin(), ShadowCasters.end(), actor);
    if (it != ShadowCasters.end()) {
        ShadowCasters.erase(it);
        Modified();
    }
}

void RigidVolumeMapper::RemoveAllShadowCasters() {
    ShadowCasters.clear();
    Modified();
}

void RigidVolumeMapper::SetShadowLight(vtkLight* light) {
    ShadowLight = light;
    Modified();
}

vtkLight* RigidVolumeMapper::GetShadowLight() const { return ShadowLight; }

void RigidVolumeMapper::SetStyleLibrary(const tetray::PackedStyles& library) {
    if (!library.consistent())
        throw Error("RigidVolumeMapper: the style library's sizes disagree (" + std::to_string(library.count) + " maps of " +
                    std::to_string(library.mapSize) + "², " + std::to_string(library.maps.size()) + " texels, a table of " +
                    std::to_string(library.lut.size()) + ")");
    StyleLibrary = library;
    StylesDirty = true;
    Modified();
}

void RigidVolumeMapper::RemoveStyleLibrary() {
    StyleLibrary.reset();
    StylesDirty = true;
    Modified();
}

void RigidVolumeMapper::UploadStyles(vtkOpenGLRenderWindow* rw, bool styles) {
    const bool have = styles && StyleLibrary;
    if (StyleMaps && StyleTable && !StylesDirty) return;
    auto make = [&](vtkSmartPointer<vtkTextureObject>& t) {
        if (!t) {
            t = vtkSmartPointer<vtkTextureObject>::New();
            t->SetContext(rw);
        }
        t->SetWrapS(vtkTextureObject::ClampToEdge);
        t->SetWrapT(vtkTextureObject::ClampToEdge);
        t->SetWrapR(vtkTextureObject::ClampToEdge);
        t->SetMinificationFilter(vtkTextureObject::Nearest);
        t->SetMagnificationFilter(vtkTextureObject::Nearest);
    };
    make(StyleMaps);
    make(StyleTable);
    if (!have) { // the samplers need textures of their own units even when unused
        float none[4] = {0, 0, 0, 0};
        StyleMaps->Create3DFromRaw(1, 1, 1, 4, VTK_FLOAT, none);
        float entry[4] = {-1, -1, 0, 0};
        StyleTable->Create2DFromRaw(1, 1, 4, VTK_FLOAT, entry);
        StyleRange[0] = 0, StyleRange[1] = 1, StyleRange[2] = 1, StyleRange[3] = 1;
        StylesDirty = StyleLibrary.has_value(); // build when first used
        return;
    }
    tetray::PackedStyles& lib = *StyleLibrary;
    StyleMaps->Create3DFromRaw(unsigned(lib.mapSize), unsigned(lib.mapSize), unsigned(lib.count), 4, VTK_FLOAT, &lib.maps[0].x);
    StyleTable->Create2DFromRaw(unsigned(lib.lut.size()), 1, 4, VTK_FLOAT, &lib.lut[0].x);
    StyleRange[0] = lib.lo;
    StyleRange[1] = lib.hi;
    StyleRange[2] = float(lib.lut.size());
    StyleRange[3] = float(lib.mapSize);
    StylesDirty = false;
}

void RigidVolumeMapper::SetStyleUniforms(vtkRenderer* ren, vtkVolume* vol, bool styles) {
    vtkUniforms* fu = vol->GetShaderProperty()->GetFragmentCustomUniforms();
    fu->SetUniformi("trephine_styles", styles ? 1 : 0);
    fu->SetUniform4f("trephine_styleRange", StyleRange);
    const float emphasis[2] = {float(StyleEmphasis[0]), float(StyleEmphasis[1])};
    fu->SetUniform2f("trephine_styleEmphasis", emphasis);
    // Index-space gradient -> eye space: the inverse transpose of index -> eye (view × prop ×
    // the image's direction × spacing).
    glm::dmat3 L(1.0);
    auto* image = vtkImageData::SafeDownCast(GetInput());
    if (image && ren && ren->GetActiveCamera()) {
        vtkMatrix4x4* view = ren->GetActiveCamera()->GetViewTransformMatrix();
        vtkMatrix4x4* prop = vol->GetMatrix();
        vtkMatrix3x3* dir = image->GetDirectionMatrix();
        double sp[3];
        image->GetSpacing(sp);
        glm::dmat3 V, P, D;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
                V[c][r] = view->GetElement(r, c);
                P[c][r] = prop->GetElement(r, c);
                D[c][r] = dir ? dir->GetElement(r, c) : (r == c ? 1.0 : 0.0);
            }
        L = V * P * D * glm::dmat3(glm::dvec3(sp[0], 0, 0), glm::dvec3(0, sp[1], 0), glm::dvec3(0, 0, sp[2]));
    }
    const double det = glm::determinant(L);
    const glm::mat3 G = std::abs(det) > 1e-30 ? glm::mat3(glm::transpose(glm::inverse(L))) : glm::mat3(1.0f);
    float g[9];
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) g[c * 3 + r] = G[c][r]; // column-major, as GL takes it
    fu->SetUniformMatrix3x3("trephine_gradientToEye", g);
    StyleMaps->Activate();
    fu->SetUniformi("trephine_styleMaps", StyleMaps->GetTextureUnit());
    StyleTable->Activate();
    fu->SetUniformi("trephine_styleTable", StyleTable->GetTextureUnit());
}

void RigidVolumeMapper::ReleaseGraphicsResources(vtkWindow* window) {
    if (StyleMaps) StyleMaps->ReleaseGraphicsResources(window);
    if (StyleTable) StyleTable->ReleaseGraphicsResources(window);
    StyleMaps = nullptr;
    StyleTable = nullptr;
    StylesDirty = true;
    if (ShadowDepth) ShadowDepth->ReleaseGraphicsResources(window);
    if (ShadowColour) ShadowColour->ReleaseGraphicsResources(window);
    if (ShadowFbo) ShadowFbo->ReleaseGraphicsResources(window);
    if (ShadowVao) ShadowVao->ReleaseGraphicsResources();
    if (BrickTexture) BrickTexture->ReleaseGraphicsResources(window);
    if (RawBrickTexture) RawBrickTexture->ReleaseGraphicsResources(window);
    if (MacroTexture) MacroTexture->ReleaseGraphicsResources(window);
    BrickTexture = nullptr;
    RawBrickTexture = nullptr;
    MacroTexture = nullptr;
    BricksDirty = true;
    ShadowDepth = nullptr;
    ShadowColour = nullptr;
    ShadowFbo = nullptr;
    ShadowVao = nullptr;
    ShadowProgram = nullptr;
    Superclass::ReleaseGraphicsResources(window);
}

void RigidVolumeMapper::BuildBricks(const int* box) {
    auto* image = vtkImageData::SafeDownCast(GetInput());
    int d[3];
    image->GetDimensions(d);
    static_assert(BrickSize == kBrickSize, "the bricks are scanned by scanMinMaxBricks");
    const int B = BrickSize;
    int nb[3];
    for (int k = 0; k < 3; ++k) nb[k] = (d[k] + B - 1) / B;
    const bool all = !box || nb[0] != BrickDims[0] || nb[1] != BrickDims[1] || nb[2] != BrickDims[2];
    if (all) {
        for (int k = 0; k < 3; ++k) BrickDims[k] = nb[k];
        BrickRaw.assign(std::size_t(2) * nb[0] * nb[1] * nb[2], 0.0f);
        BrickDilated = BrickRaw;
    }
    // Bricks to recompute: those whose support (one voxel beyond) meets the box.
    int lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
        lo[k] = all ? 0 : std::max(0, (box[2 * k] - 1) / B);
        hi[k] = all ? nb[k] - 1 : std::min(nb[k] - 1, (box[2 * k + 1] + 1) / B);
    }
    const void* ptr = image->GetScalarPointer();
    const auto bidx = [&](int x, int y, int z) { return 2 * ((std::size_t(z) * nb[1] + std::size_t(y)) * nb[0] + std::size_t(x)); };
    const auto scan = [&](const auto* v) {
        scanMinMaxBricks(v, glm::ivec3(d[0], d[1], d[2]), glm::ivec3(lo[0], lo[1], lo[2]), glm::ivec3(hi[0], hi[1], hi[2]), BrickRaw.data());
    };
    switch (image->GetScalarType()) {
        vtkTemplateMacro(scan(static_cast<const VTK_TT*>(ptr)));
    default: return;
    }
    // Dilate by BrickDilation bricks where anything changed.
    const int D = BrickDilation;
    for (int k = 0; k < 3; ++k) lo[k] = std::max(0, lo[k] - D), hi[k] = std::min(nb[k] - 1, hi[k] + D);
    for (int bz = lo[2]; bz <= hi[2]; ++bz)
        for (int by = lo[1]; by <= hi[1]; ++by)
            for (int bx = lo[0]; bx <= hi[0]; ++bx) {
                float mn = std::numeric_limits<float>::max(), mx = -mn;
                for (int z = std::max(0, bz - D); z <= std::min(nb[2] - 1, bz + D); ++z)
                    for (int y = std::max(0, by - D); y <= std::min(nb[1] - 1, by + D); ++y)
                        for (int x = std::max(0, bx - D); x <= std::min(nb[0] - 1, bx + D); ++x) {
                            mn = std::min(mn, BrickRaw[bidx(x, y, z)]);
                            mx = std::max(mx, BrickRaw[bidx(x, y, z) + 1]);
                        }
                BrickDilated[bidx(bx, by, bz)] = mn;
                BrickDilated[bidx(bx, by, bz) + 1] = mx;
            }
    // The coarse level of the whole-ray traversal: MacroSize³ bricks per macro brick, each with
    // the range of its bricks (not dilated), where any of them changed.
    const int M = MacroSize;
    int nm[3];
    for (int k = 0; k < 3; ++k) nm[k] = (nb[k] + M - 1) / M;
    if (all || MacroDims[0] != nm[0] || MacroDims[1] != nm[1] || MacroDims[2] != nm[2]) {
        for (int k = 0; k < 3; ++k) MacroDims[k] = nm[k], lo[k] = 0, hi[k] = nb[k] - 1;
        MacroRaw.assign(std::size_t(2) * nm[0] * nm[1] * nm[2], 0.0f);
    }
    for (int mz = lo[2] / M; mz <= hi[2] / M; ++mz)
        for (int my = lo[1] / M; my <= hi[1] / M; ++my)
            for (int mx = lo[0] / M; mx <= hi[0] / M; ++mx) {
                float mn = std::numeric_limits<float>::max(), mxv = -mn;
                for (int z = mz * M; z < std::min(nb[2], (mz + 1) * M); ++z)
                    for (int y = my * M; y < std::min(nb[1], (my + 1) * M); ++y)
                        for (int x = mx * M; x < std::min(nb[0], (mx + 1) * M); ++x) {
                            mn = std::min(mn, BrickRaw[bidx(x, y, z)]);
                            mxv = std::max(mxv, BrickRaw[bidx(x, y, z) + 1]);
                        }
                const std::size_t m = 2 * ((std::size_t(mz) * nm[1] + std::size_t(my)) * nm[0] + std::size_t(mx));
                MacroRaw[m] = mn;
                MacroRaw[m + 1] = mxv;
            }
    BricksDirty = true;
}

void RigidVolumeMapper::UploadBricks(vtkOpenGLRenderWindow* rw) {
    // The dilated bricks (per-step lookups), the raw ones and their macro bricks (the whole-ray
    // traversal's two levels).
    const auto upload = [&](vtkSmartPointer<vtkTextureObject>& tex, const std::vector<float>& data, const int* dims) {
        if (!tex) {
            tex = vtkSmartPointer<vtkTextureObject>::New();
            tex->SetContext(rw);
        }
        tex->SetWrapS(vtkTextureObject::ClampToEdge);
        tex->SetWrapT(vtkTextureObject::ClampToEdge);
        tex->SetWrapR(vtkTextureObject::ClampToEdge);
        tex->SetMinificationFilter(vtkTextureObject::Nearest);
        tex->SetMagnificationFilter(vtkTextureObject::Nearest);
        if (data.empty()) {
            const float none[2] = {0, 0};
            tex->Create3DFromRaw(1, 1, 1, 2, VTK_FLOAT, const_cast<float*>(none));
        } else {
            tex->Create3DFromRaw(unsigned(dims[0]), unsigned(dims[1]), unsigned(dims[2]), 2, VTK_FLOAT, const_cast<float*>(data.data()));
        }
    };
    upload(BrickTexture, BrickDilated, BrickDims);
    upload(RawBrickTexture, BrickRaw, BrickDims);
    upload(MacroTexture, MacroRaw, MacroDims);
    BricksDirty = false;
}

void RigidVolumeMapper::UpdateReplacements(vtkVolume* vol, bool iso, bool shadows, bool styles) {
    const int nIso = vol->GetProperty()->GetIsoSurfaceValues()->GetNumberOfContours();
    const bool composite = GetBlendMode() == COMPOSITE_BLEND;
    const std::string key = std::to_string(iso) + "/" + std::to_string(nIso) + "/" + std::to_string(shadows) + "/" +
                            std::to_string(composite) + "/" + std::to_string(styles);
    if (key == ReplacementKey) return;
    ReplacementKey = key;
    vtkShaderProperty* sp = vol->GetShaderProperty();
    for (const char* tag : {kTagUniforms, kTagFunctions, kTagJitter, kTagDepthInit, kTagShading, kTagDepthExit, kTagShadingExit})
        sp->ClearFragmentShaderReplacement(tag, true);
    const std::string keep = "\n";
    sp->AddFragmentShaderReplacement(kTagUniforms, true, shaderSnippet("trephine_uniforms_dec.glsl"), false);
    std::string functions = (styles ? std::string("#define TREPHINE_STYLES 1\n") : std::string()) + shaderSnippet("trephine_functions_dec.glsl");
    replaceAll(functions, "TREPHINE_NISO", std::to_string(std::max(1, nIso)));
    sp->AddFragmentShaderReplacement(kTagFunctions, true, functions + keep + kTagFunctions, false);
    sp->AddFragmentShaderReplacement(kTagJitter, true, shaderSnippet("trephine_jitter_init.glsl") + keep + kTagJitter,
                                     false);
    sp->AddFragmentShaderReplacement(kTagDepthInit, true,
                                     shaderSnippet("trephine_depth_init.glsl") + keep + kTagDepthInit, false);
    sp->AddFragmentShaderReplacement(kTagDepthExit, true,
                                     shaderSnippet("trephine_depth_exit.glsl") + keep + kTagDepthExit, false);
    if (iso) {
        std::string impl = shaderSnippet("trephine_iso_impl.glsl");
        replaceAll(impl, "TREPHINE_NISO", std::to_string(std::max(1, nIso)));
        sp->AddFragmentShaderReplacement(kTagShading, true, impl, false);
        sp->AddFragmentShaderReplacement(kTagShadingExit, true, shaderSnippet("trephine_iso_exit.glsl") + keep + kTagShadingExit,
                                         false);
    } else if (styles && composite) {
        sp->AddFragmentShaderReplacement(kTagShading, true, shaderSnippet("trephine_styled_impl.glsl"), false);
    } else if (shadows && composite) {
        sp->AddFragmentShaderReplacement(kTagShading, true, shaderSnippet("trephine_composite_impl.glsl"), false);
    }
}

bool RigidVolumeMapper::RenderShadowMap(vtkRenderer* ren, vtkVolume* vol) {
    auto* rw = vtkOpenGLRenderWindow::SafeDownCast(ren->GetRenderWindow());
    if (!rw) return false;
    // The casters' triangles in world coordinates.
    std::vector<float> verts;
    std::vector<GLuint> indices;
    for (const auto& actor : ShadowCasters) {
        if (!actor->GetVisibility()) continue;
        auto* mapper = vtkPolyDataMapper::SafeDownCast(actor->GetMapper());
        if (!mapper) continue;
        mapper->Update();
        vtkPolyData* pd = mapper->GetInput();
        if (!pd || !pd->GetPoints()) continue;
        vtkMatrix4x4* m = actor->GetMatrix();
        const GLuint base = GLuint(verts.size() / 3);
        for (vtkIdType i = 0; i < pd->GetNumberOfPoints(); ++i) {
            double p[4] = {0, 0, 0, 1}, w[4];
            pd->GetPoint(i, p);
            m->MultiplyPoint(p, w);
            for (int k = 0; k < 3; ++k) verts.push_back(float(w[k] / w[3]));
        }
        vtkCellArray* polys = pd->GetPolys();
        vtkIdType n;
        const vtkIdType* ids;
        for (polys->InitTraversal(); polys->GetNextCell(n, ids);)
            for (vtkIdType k = 1; k + 1 < n; ++k)
                for (vtkIdType c : {ids[0], ids[k], ids[k + 1]}) indices.push_back(base + GLuint(c));
        vtkCellArray* strips = pd->GetStrips();
        for (strips->InitTraversal(); strips->GetNextCell(n, ids);)
            for (vtkIdType k = 0; k + 2 < n; ++k)
                for (vtkIdType c : {ids[k], ids[k + 1], ids[k + 2]}) indices.push_back(base + GLuint(c));
    }
    if (indices.empty()) return false;

    // Light frame: w along the light, u and v across it.
    const auto d = shadowDirection(ren, ShadowLight);
    double up[3] = {0, 0, 1};
    if (std::abs(d[2]) > 0.9) up[0] = 1, up[2] = 0;
    double u[3] = {d[1] * up[2] - d[2] * up[1], d[2] * up[0] - d[0] * up[2], d[0] * up[1] - d[1] * up[0]};
    const double un = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (double& x : u) x /= un;
    const double v[3] = {d[1] * u[2] - d[2] * u[1], d[2] * u[0] - d[0] * u[2], d[0] * u[1] - d[1] * u[0]};
    auto dot = [](const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
    double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                    std::numeric_limits<double>::max()};
    double hi[3] = {-lo[0], -lo[1], -lo[2]};
    auto extend = [&](const double* p, bool xy) {
        const double c[3] = {dot(p, u), dot(p, v), dot(p, d.data())};
        for (int k = xy ? 0 : 2; k < 3; ++k) lo[k] = std::min(lo[k], c[k]), hi[k] = std::max(hi[k], c[k]);
    };
    for (std::size_t i = 0; i < verts.size(); i += 3) {
        const double p[3] = {verts[i], verts[i + 1], verts[i + 2]};
        extend(p, true);
    }
    double b[6];
    vol->GetBounds(b);
    for (int c = 0; c < 8; ++c) {
        const double p[3] = {b[c & 1], b[2 + ((c >> 1) & 1)], b[4 + ((c >> 2) & 1)]};
        extend(p, false);
    }
    const double margin = 0.02 * std::max(hi[0] - lo[0], hi[1] - lo[1]) + 1e-3;
    for (int k = 0; k < 2; ++k) lo[k] -= margin, hi[k] += margin;
    const double zm = 0.01 * (hi[2] - lo[2]) + 1e-3;
    lo[2] -= zm, hi[2] += zm;
    // World → [0,1]^3 (column-major for GL).
    const double* axes[3] = {u, v, d.data()};
    float clip[16];
    for (int r = 0; r < 3; ++r) {
        const double s = 1.0 / (hi[r] - lo[r]);
        for (int c = 0; c < 3; ++c) {
            ShadowMatrix[c * 4 + r] = float(axes[r][c] * s);
            clip[c * 4 + r] = float(2.0 * axes[r][c] * s);
        }
        ShadowMatrix[12 + r] = float(-lo[r] * s);
        clip[12 + r] = float(-2.0 * lo[r] * s - 1.0);
    }
    for (int c = 0; c < 3; ++c) ShadowMatrix[c * 4 + 3] = clip[c * 4 + 3] = 0.0f;
    ShadowMatrix[15] = clip[15] = 1.0f;

    // Render the casters' depth from the light.
    const int res = ShadowMapResolution;
    if (!ShadowDepth || int(ShadowDepth->GetWidth()) != res) {
        ShadowDepth = vtkSmartPointer<vtkTextureObject>::New();
        ShadowDepth->SetContext(rw);
        ShadowDepth->SetWrapS(vtkTextureObject::ClampToEdge);
        ShadowDepth->SetWrapT(vtkTextureObject::ClampToEdge);
        ShadowDepth->SetMinificationFilter(vtkTextureObject::Nearest);
        ShadowDepth->SetMagnificationFilter(vtkTextureObject::Nearest);
        ShadowDepth->AllocateDepth(unsigned(res), unsigned(res), vtkTextureObject::Float32);
        ShadowColour = vtkSmartPointer<vtkTextureObject>::New();
        ShadowColour->SetContext(rw);
        ShadowColour->Allocate2D(unsigned(res), unsigned(res), 4, VTK_UNSIGNED_CHAR);
        ShadowFbo = vtkSmartPointer<vtkOpenGLFramebufferObject>::New();
        ShadowFbo->SetContext(rw);
    }
    if (!ShadowVao) ShadowVao = vtkSmartPointer<vtkOpenGLVertexArrayObject>::New();
    vtkOpenGLState* ost = rw->GetState();
    ost->PushFramebufferBindings();
    ShadowFbo->Bind();
    ShadowFbo->AddColorAttachment(0, ShadowColour);
    ShadowFbo->AddDepthAttachment(ShadowDepth);
    ShadowFbo->ActivateDrawBuffers(1);
    {
        vtkOpenGLState::ScopedglViewport sv(ost);
        vtkOpenGLState::ScopedglDepthMask sdm(ost);
        vtkOpenGLState::ScopedglDepthFunc sdf(ost);
        vtkOpenGLState::ScopedglClearColor scc(ost);
        vtkOpenGLState::ScopedglEnableDisable sdt(ost, GL_DEPTH_TEST), sbl(ost, GL_BLEND), scf(ost, GL_CULL_FACE),
            ssc(ost, GL_SCISSOR_TEST);
        ost->vtkglViewport(0, 0, res, res);
        ost->vtkglEnable(GL_DEPTH_TEST);
        ost->vtkglDisable(GL_BLEND);
        ost->vtkglDisable(GL_CULL_FACE);
        ost->vtkglDisable(GL_SCISSOR_TEST);
        ost->vtkglDepthMask(GL_TRUE);
        ost->vtkglDepthFunc(GL_LESS);
        ost->vtkglClearDepth(1.0);
        ost->vtkglClearColor(0, 0, 0, 0);
        ost->vtkglClear(GL_DEPTH_BUFFER_BIT | GL_COLOR_BUFFER_BIT);
        ShadowProgram = rw->GetShaderCache()->ReadyShaderProgram(kShadowVs, kShadowFs, "");
        if (ShadowProgram) {
            ShadowProgram->SetUniformMatrix4x4("MCDCMatrix", clip);
            vtkOpenGLRenderUtilities::RenderTriangles(verts.data(), unsigned(verts.size() / 3), indices.data(),
                                                      unsigned(indices.size()), nullptr, ShadowProgram, ShadowVao);
        }
    }
    ost->PopFramebufferBindings();
    return ShadowProgram != nullptr;
}

void RigidVolumeMapper::GPURender(vtkRenderer* ren, vtkVolume* vol) {
    auto* rw = vtkOpenGLRenderWindow::SafeDownCast(ren->GetRenderWindow());
    const bool single = singleComponent(vtkImageData::SafeDownCast(GetInput()));
    const int blend = GetBlendMode();
    const bool iso = single && Refinement && blend == ISOSURFACE_BLEND;
    bool shadows = single && ShadowMode != ShadowsOff && !ShadowCasters.empty() &&
                   (blend == ISOSURFACE_BLEND || blend == COMPOSITE_BLEND);
    if (shadows) shadows = RenderShadowMap(ren, vol);
    if (!ShadowDepth) { // the sampler needs a depth texture of its own unit even when unused
        ShadowDepth = vtkSmartPointer<vtkTextureObject>::New();
        ShadowDepth->SetContext(rw);
        ShadowDepth->AllocateDepth(1, 1, vtkTextureObject::Float32);
    }
    const bool styles = single && StyleRendering && StyleLibrary && (iso || blend == COMPOSITE_BLEND);
    UpdateReplacements(vol, iso, shadows, styles);
    UploadStyles(rw, styles);
    LastRenderStyled = styles;

    // Thin-surface-safe stepping: the brick grid, rebuilt when the input changed.
    auto* image = vtkImageData::SafeDownCast(GetInput());
    bool useBricks = false;
    int fineSteps = 1;
    if (iso && SubStepping && image) {
        double sp[3];
        image->GetSpacing(sp);
        const double minSpacing = std::max(1e-9, std::min({std::abs(sp[0]), std::abs(sp[1]), std::abs(sp[2])}));
        const double stepVoxels = double(GetSampleDistance()) / minSpacing;
        fineSteps = std::clamp(int(std::ceil(stepVoxels / SubStepVoxels - 1e-9)), 1, 64);
        // Dilate by as many bricks as a step spans, so a step cannot leave what one lookup covers.
        const int dilation = std::max(1, int(std::ceil(stepVoxels / double(BrickSize) - 1e-9)));
        useBricks = dilation <= 4;
        // The whole-ray traversal reads the raw bricks whatever the step (the dilated ones are
        // then built at most 4 wide, unused beyond).
        const bool need = useBricks || (ExactCrossings && BrickTraversal);
        const int build = std::min(dilation, 4);
        const vtkMTimeType t = std::max(image->GetMTime(), image->GetPointData()->GetScalars()->GetMTime());
        if (need && (BrickDilated.empty() || t > BrickBuiltFor || build != BrickDilation)) {
            BrickDilation = build;
            BuildBricks(nullptr);
            BrickBuiltFor = t;
        }
    }
    if (!BrickTexture || !RawBrickTexture || !MacroTexture || BricksDirty) UploadBricks(rw);
    const int* dims = image ? image->GetDimensions() : nullptr;
    float brickScale[3] = {1, 1, 1}, brickOffset[3] = {0, 0, 0};
    if (dims && BrickDims[0] > 0)
        for (int k = 0; k < 3; ++k) {
            const double span = double(BrickSize) * BrickDims[k];
            brickScale[k] = float(dims[k] / span);
            brickOffset[k] = float(-0.5 / span);
        }

    // Exact crossings (and exact gradients) read voxels by texelFetch: only where the volume is
    // one texture block.
    bool singleBlock = dims && dims[0] > 1 && dims[1] > 1 && dims[2] > 1;
    if (singleBlock && !AssembledInputs.empty()) {
        vtkVolumeTexture* vt = AssembledInputs.begin()->second.Texture;
        if (vt) {
            const auto& parts = vt->GetPartitions();
            singleBlock = parts[0] * parts[1] * parts[2] <= 1;
        }
    }
    const bool exact = iso && SubStepping && ExactCrossings && singleBlock;
    const bool wholeRay = exact && BrickTraversal && !GetCropping() && !BrickRaw.empty();
    LastRenderWholeRay = wholeRay;
    const float volumeDims[3] = {dims ? float(dims[0]) : 1.0f, dims ? float(dims[1]) : 1.0f, dims ? float(dims[2]) : 1.0f};

    const bool writeDepth = iso && WriteDepth;
    vtkUniforms* fu = vol->GetShaderProperty()->GetFragmentCustomUniforms();
    fu->SetUniformf("trephine_jitter", float(Jitter));
    fu->SetUniformi("trephine_refineIterations", RefinementIterations);
    fu->SetUniformi("trephine_writeDepth", writeDepth ? 1 : 0);
    fu->SetUniformi("trephine_shadowMode", shadows ? ShadowMode : 0);
    fu->SetUniformMatrix4x4("trephine_shadowMatrix", ShadowMatrix);
    fu->SetUniformf("trephine_shadowBias", float(ShadowBias));
    fu->SetUniformf("trephine_softOffset", float(SoftShadowOffset));
    fu->SetUniformf("trephine_shadowTexel", 1.0f / float(std::max(1u, ShadowDepth->GetWidth())));
    fu->SetUniformf("trephine_shadowStrength", float(ShadowStrength));
    fu->SetUniformi("trephine_fineSteps", fineSteps);
    fu->SetUniformi("trephine_useBricks", useBricks ? 1 : 0);
    fu->SetUniform3f("trephine_brickScale", brickScale);
    fu->SetUniform3f("trephine_brickOffset", brickOffset);
    fu->SetUniformi("trephine_exactCells", exact ? 1 : 0);
    fu->SetUniformi("trephine_wholeRay", wholeRay ? 1 : 0);
    const float brickDims[3] = {float(BrickDims[0]), float(BrickDims[1]), float(BrickDims[2])};
    fu->SetUniform3f("trephine_brickDims", brickDims);
    const float macroDims[3] = {float(MacroDims[0]), float(MacroDims[1]), float(MacroDims[2])};
    fu->SetUniform3f("trephine_macroDims", macroDims);
    fu->SetUniformi("trephine_singleBlock", singleBlock ? 1 : 0);
    fu->SetUniformi("trephine_isoTail", IsoTail ? 1 : 0);
    fu->SetUniform3f("trephine_volumeDims", volumeDims);
    ShadowDepth->Activate();
    fu->SetUniformi("trephine_shadowMap", ShadowDepth->GetTextureUnit());
    BrickTexture->Activate();
    fu->SetUniformi("trephine_bricks", BrickTexture->GetTextureUnit());
    RawBrickTexture->Activate();
    fu->SetUniformi("trephine_rawBricks", RawBrickTexture->GetTextureUnit());
    MacroTexture->Activate();
    fu->SetUniformi("trephine_macroBricks", MacroTexture->GetTextureUnit());
    SetStyleUniforms(ren, vol, styles);

    vtkOpenGLState* ost = rw->GetState();
    if (writeDepth) {
        // VTK's volume pass disables depth writes through the state cache; keep the GL mask on
        // while the cache says off, so our gl_FragDepth lands in the depth buffer.
        vtkOpenGLState::ScopedglDepthFunc sdf(ost);
        unsigned char previous = 1;
        ost->vtkglGetBooleanv(GL_DEPTH_WRITEMASK, &previous);
        ost->vtkglDepthFunc(GL_LEQUAL);
        ost->vtkglDepthMask(GL_FALSE);
        glDepthMask(GL_TRUE);
        Superclass::GPURender(ren, vol);
        glDepthMask(GL_FALSE);
        ost->vtkglDepthMask(previous ? GL_TRUE : GL_FALSE);
    } else {
        Superclass::GPURender(ren, vol);
    }
    StyleTable->Deactivate();
    StyleMaps->Deactivate();
    BrickTexture->Deactivate();
    RawBrickTexture->Deactivate();
    MacroTexture->Deactivate();
    ShadowDepth->Deactivate();
}

bool RigidVolumeMapper::UpdateSubExtent(vtkRenderer* ren, const int extent[6]) {
    auto* image = vtkImageData::SafeDownCast(GetInput());
    if (!image || !singleComponent(image) || AssembledInputs.empty() || !ren) return false;
    vtkVolumeTexture* vt = AssembledInputs.begin()->second.Texture;
    if (!vt) return false;
    const auto& parts = vt->GetPartitions();
    if (parts[0] * parts[1] * parts[2] > 1) return false;
    vtkVolumeTexture::VolumeBlock* block = vt->GetCurrentBlock();
    if (!block || !block->TextureObject) return false;
    vtkDataArray* scalars = image->GetPointData()->GetScalars();
    const int type = scalars->GetDataType();
    if (type != VTK_UNSIGNED_CHAR && type != VTK_SIGNED_CHAR && type != VTK_CHAR && type != VTK_SHORT &&
        type != VTK_UNSIGNED_SHORT && type != VTK_FLOAT)
        return false; // VTK converts these on upload; re-uploading raw values would not match
    int whole[6];
    image->GetExtent(whole);
    int e[6];
    for (int k = 0; k < 3; ++k) {
        e[2 * k] = std::max(extent[2 * k], whole[2 * k]);
        e[2 * k + 1] = std::min(extent[2 * k + 1], whole[2 * k + 1]);
        if (e[2 * k] > e[2 * k + 1]) return true; // empty: nothing to upload
    }
    vtkTextureObject* tex = block->TextureObject;
    if (int(tex->GetWidth()) != whole[1] - whole[0] + 1 || int(tex->GetHeight()) != whole[3] - whole[2] + 1 ||
        int(tex->GetDepth()) != whole[5] - whole[4] + 1)
        return false;
    auto* rw = vtkOpenGLRenderWindow::SafeDownCast(ren->GetRenderWindow());
    if (!rw) return false;
    rw->MakeCurrent();
    const int nx = whole[1] - whole[0] + 1, ny = whole[3] - whole[2] + 1;
    const void* ptr = image->GetScalarPointer(e[0], e[2], e[4]);
    tex->Activate();
    GLint rowLength = 0, imageHeight = 0, alignment = 4;
    glGetIntegerv(GL_UNPACK_ROW_LENGTH, &rowLength);
    glGetIntegerv(GL_UNPACK_IMAGE_HEIGHT, &imageHeight);
    glGetIntegerv(GL_UNPACK_ALIGNMENT, &alignment);
    glPixelStorei(GL_UNPACK_ROW_LENGTH, nx);
    glPixelStorei(GL_UNPACK_IMAGE_HEIGHT, ny);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexSubImage3D(GL_TEXTURE_3D, 0, e[0] - whole[0], e[2] - whole[2], e[4] - whole[4], e[1] - e[0] + 1,
                    e[3] - e[2] + 1, e[5] - e[4] + 1, tex->GetFormat(type, 1, false), tex->GetDataType(type), ptr);
    glPixelStorei(GL_UNPACK_ROW_LENGTH, rowLength);
    glPixelStorei(GL_UNPACK_IMAGE_HEIGHT, imageHeight);
    glPixelStorei(GL_UNPACK_ALIGNMENT, alignment);
    tex->Deactivate();
    SubExtentVoxelsUploaded += (long long)(e[1] - e[0] + 1) * (e[3] - e[2] + 1) * (e[5] - e[4] + 1);
    if (!BrickDilated.empty()) BuildBricks(e); // uploaded with the next render
    return glGetError() == GL_NO_ERROR;
}

} // namespace trephine::viewer
