// Trephine (resources/shaders/trephine_functions_dec.glsl): helpers of the refined isosurface,
// jittering and received shadows. Inserted after VTK's computeColor(), before the picking declarations.
float trephine_sceneDepth = 1.0;   // window depth already in the depth buffer
float trephine_depth = 1.0;        // window depth of the first opaque hit
bool trephine_hit = false;
vec3 trephine_prevPos;
float trephine_prevValue;

// A 32-bit integer hash (PCG-style) of the pixel: white noise in [0, 1).
float trephine_noise(vec2 fragCoord)
{
  uvec2 q = uvec2(fragCoord);
  uint h = q.x * 747796405u + q.y * 2891336453u + 12345u;
  h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
  h = (h >> 22u) ^ h;
  return float(h) * (1.0 / 4294967296.0);
}

// The scalar at a texture position, normalised like VTK's (0..1 over the scalar range).
float trephine_scalar(vec3 texPos)
{
  return texture3D(in_volume[0], texPos).r * in_volume_scale[0].r + in_volume_bias[0].r;
}

// Texture coordinates -> world, the inverse of VTK's own ray-termination mapping.
vec4 trephine_world(vec3 texPos)
{
  vec4 w = in_volumeMatrix[0] * (inverse(ip_inverseTextureDataAdjusted) * vec4(texPos, 1.0));
  return w / w.w;
}

float trephine_windowDepth(vec3 texPos)
{
  vec4 c = in_projectionMatrix * (in_modelViewMatrix * trephine_world(texPos));
  float z = c.z / c.w;
  return 0.5 * (gl_DepthRange.far - gl_DepthRange.near) * z +
         0.5 * (gl_DepthRange.far + gl_DepthRange.near);
}

// Fraction of the light reaching a texture position: 1 lit, 1 - strength in full shadow.
float trephine_lightFraction(vec3 texPos)
{
  if (trephine_shadowMode == 0) return 1.0;
  vec4 s = trephine_shadowMatrix * trephine_world(texPos);
  vec3 p = s.xyz / s.w;
  if (p.x < 0.0 || p.x > 1.0 || p.y < 0.0 || p.y > 1.0) return 1.0;
  float z = min(p.z, 1.0) - trephine_shadowBias;
  float lit = 0.0;
  if (trephine_shadowMode == 1)
  {
    lit = z > texture2D(trephine_shadowMap, p.xy).r ? 0.0 : 1.0;
  }
  else
  {
    // Percentage-closer filtering: 5x5 taps spaced trephine_softOffset texels apart.
    float d = trephine_softOffset * trephine_shadowTexel;
    for (int i = -2; i <= 2; ++i)
      for (int j = -2; j <= 2; ++j)
        lit += z > texture2D(trephine_shadowMap, p.xy + vec2(float(i), float(j)) * d).r ? 0.0 : 1.0;
    lit *= 1.0 / 25.0;
  }
  return 1.0 - trephine_shadowStrength * (1.0 - lit);
}

// VTK's shaded colour at a texture position (its lighting reads the gradient at g_dataPos),
// with the direct light (diffuse and specular) scaled by the shadow; ambient stays.
vec4 trephine_shade(vec4 scalar, float opacity, vec3 texPos)
{
  vec3 saved = g_dataPos;
  g_dataPos = texPos;
  vec4 c = computeColor(scalar, opacity);
  if (trephine_shadowMode != 0)
  {
    vec3 ambient = in_ambient[0] * texture2D(in_colorTransferFunc_0[0], vec2(scalar.w, 0.0)).rgb;
    c.rgb = ambient + trephine_lightFraction(texPos) * (c.rgb - ambient);
  }
  g_dataPos = saved;
  return c;
}

// ---- Lit-sphere styles (reference 3.3.3; the CPU twin is lookupSphere and the styled branch of
// takeSample in viewer/tetray/tetray_kernels.h, which these follow line by line so that the
// renderers agree).

// The raw scalar (e.g. HU) of a normalised one.
float trephine_raw(float normalised)
{
  vec2 r = in_scalarsRange[0];
  return r.x + (r.y - r.x) * normalised;
}

// The scalar at a texture position, trilinear from the eight voxels with full-precision weights
// (the texture unit's are 8-bit on some GPUs and on llvmpipe); single-block volumes only.
float trephine_scalarExact(vec3 texPos)
{
  vec3 x = clamp(texPos * trephine_volumeDims - 0.5, vec3(0.0), trephine_volumeDims - 1.0);
  ivec3 i = min(ivec3(x), ivec3(trephine_volumeDims) - 2);
  vec3 f = x - vec3(i);
  float c000 = texelFetch(in_volume[0], i, 0).r, c100 = texelFetch(in_volume[0], i + ivec3(1, 0, 0), 0).r;
  float c010 = texelFetch(in_volume[0], i + ivec3(0, 1, 0), 0).r, c110 = texelFetch(in_volume[0], i + ivec3(1, 1, 0), 0).r;
  float c001 = texelFetch(in_volume[0], i + ivec3(0, 0, 1), 0).r, c101 = texelFetch(in_volume[0], i + ivec3(1, 0, 1), 0).r;
  float c011 = texelFetch(in_volume[0], i + ivec3(0, 1, 1), 0).r, c111 = texelFetch(in_volume[0], i + ivec3(1, 1, 1), 0).r;
  float v = mix(mix(mix(c000, c100, f.x), mix(c010, c110, f.x), f.y), mix(mix(c001, c101, f.x), mix(c011, c111, f.x), f.y), f.z);
  return v * in_volume_scale[0].r + in_volume_bias[0].r;
}

float trephine_sample(vec3 p, bool exact) { return exact ? trephine_scalarExact(p) : trephine_scalar(p); }

// The index-space gradient (raw units per voxel): central differences half a voxel either side.
// `exact`: full-precision trilinear weights (where one gradient is taken per pixel: the
// isosurface; at a thin plate the two sides nearly cancel and 8-bit weights would show).
vec3 trephine_indexGradient(vec3 p, bool exact)
{
  vec3 h = 0.5 / trephine_volumeDims;
  vec2 r = in_scalarsRange[0];
  return (r.y - r.x) * vec3(trephine_sample(p + vec3(h.x, 0.0, 0.0), exact) - trephine_sample(p - vec3(h.x, 0.0, 0.0), exact),
                            trephine_sample(p + vec3(0.0, h.y, 0.0), exact) - trephine_sample(p - vec3(0.0, h.y, 0.0), exact),
                            trephine_sample(p + vec3(0.0, 0.0, h.z), exact) - trephine_sample(p - vec3(0.0, 0.0, h.z), exact));
}

// The style table's entry at a raw scalar (nearest: style indices do not interpolate).
vec4 trephine_styleEntry(float raw)
{
  float n = trephine_styleRange.z;
  float x = clamp((raw - trephine_styleRange.x) / (trephine_styleRange.y - trephine_styleRange.x) * (n - 1.0), 0.0, n - 1.0);
  return texelFetch(trephine_styleTable, ivec2(int(x + 0.5), 0), 0);
}

// Sphere map k at an eye-space unit normal (the side facing the viewer), bilinear by hand (the
// CPU's weights, not the texture unit's 8-bit ones).
vec4 trephine_sphere(int k, vec3 n)
{
  if (n.z < 0.0) n = -n;
  int N = int(trephine_styleRange.w);
  float r = sqrt(n.x * n.x + n.y * n.y), lim = 1.0 - 1.0 / float(N);
  float q = r > lim ? lim / r : 1.0;
  float fx = 0.5 * (n.x * q + 1.0) * float(N) - 0.5, fy = 0.5 * (1.0 - n.y * q) * float(N) - 0.5;
  int x0 = clamp(int(floor(fx)), 0, N - 1), y0 = clamp(int(floor(fy)), 0, N - 1);
  int x1 = min(x0 + 1, N - 1), y1 = min(y0 + 1, N - 1);
  float ax = clamp(fx - float(x0), 0.0, 1.0), ay = clamp(fy - float(y0), 0.0, 1.0);
  vec4 c00 = texelFetch(trephine_styleMaps, ivec3(x0, y0, k), 0), c10 = texelFetch(trephine_styleMaps, ivec3(x1, y0, k), 0);
  vec4 c01 = texelFetch(trephine_styleMaps, ivec3(x0, y1, k), 0), c11 = texelFetch(trephine_styleMaps, ivec3(x1, y1, k), 0);
  return (c00 * (1.0 - ax) + c10 * ax) * (1.0 - ay) + (c01 * (1.0 - ax) + c11 * ax) * ay;
}

// The styled colour (premultiplied) of a table entry at a texture position with index gradient
// g: the outward normal of a dense material is -gradient, looked up in eye space; the received
// shadow dims the map (its lighting is baked in: ambient and direct alike).
vec4 trephine_styleShade(vec4 e, vec3 texPos, vec3 g)
{
  vec3 ge = trephine_gradientToEye * g;
  float gl = length(ge);
  vec3 n = gl > 1e-6 ? -ge / gl : vec3(0.0, 0.0, 1.0);
  vec4 m = trephine_sphere(int(e.x), n);
  if (e.y >= 0.0 && e.z > 0.0) m = m * (1.0 - e.z) + trephine_sphere(int(e.y), n) * e.z;
  if (trephine_shadowMode != 0) m.rgb *= trephine_lightFraction(texPos);
  return m;
}

// A crossing of `iso` at a texture position: shaded there, composited under what the ray has
// gathered; the first hit that makes the pixel opaque gives the depth.
void trephine_compositeCrossing(vec3 p, float iso)
{
  vec4 vs = vec4(iso);
  vec4 c;
#ifdef TREPHINE_STYLES
  // Compiled in only while styles are on (the mapper's replacement key): on llvmpipe the style
  // path in this function made the unstyled isosurface 2.4x slower.
  vec4 e = trephine_styleEntry(trephine_raw(iso));
  if (e.x >= 0.0)
  {
    // The style the style transfer function gives this isovalue, under the isovalue's opacity.
    c = computeOpacity(vs) * trephine_styleShade(e, p, trephine_indexGradient(p, trephine_singleBlock == 1));
  }
  else
#endif
  {
    c = trephine_shade(vs, computeOpacity(vs), p);
    c.rgb *= c.a;
  }
  g_fragColor = (1.0 - g_fragColor.a) * c + g_fragColor;
  if (!trephine_hit && g_fragColor.a >= 0.5)
  {
    trephine_hit = true;
    trephine_depth = trephine_windowDepth(p);
  }
}

// Reference Eq. 3.6-3.7: the crossing of `iso` between a (value va) and b (value vb), which lie
// on either side of it. Secant step, then keep the half that still brackets the crossing; the
// division is guarded where the two values are equal. A last secant step without a fetch.
vec3 trephine_refine(vec3 a, float va, vec3 b, float vb, float iso)
{
  if (trephine_refineIterations < 0) return b;
  for (int i = 0; i < trephine_refineIterations; ++i)
  {
    float d = vb - va;
    float f = abs(d) > 1e-7 ? clamp((iso - va) / d, 0.0, 1.0) : 0.5;
    vec3 m = mix(a, b, f);
    float vm = trephine_scalar(m);
    if ((vm - iso) * (va - iso) > 0.0) { a = m; va = vm; }
    else { b = m; vb = vm; }
  }
  float d = vb - va;
  float f = abs(d) > 1e-7 ? clamp((iso - va) / d, 0.0, 1.0) : 0.5;
  return mix(a, b, f);
}

// Can a crossing of an isovalue other than the interval [below, above] hold lie within a step
// of texPos? The brick grid holds each brick's min and max over its trilinear support, dilated
// by one brick, so a step shorter than a brick cannot leave what the lookup covers.
bool trephine_mayCross(vec3 texPos, float below, float above)
{
  if (trephine_useBricks == 0) return true;
  vec2 mm = texture3D(trephine_bricks, texPos * trephine_brickScale + trephine_brickOffset).rg;
  vec2 r = in_scalarsRange[0];
  mm = (mm - vec2(r.x)) / (r.y - r.x);
  return mm.y >= above || mm.x <= below;
}

// ---- Exact crossings inside a cell (Marmitt et al. 2004; the CPU twin is
// simulation/image/cell_crossing.h): along a ray the trilinear field of one cell is a cubic in
// the ray parameter, so a crossing is found from the cubic's extrema as well as its end values —
// a lens of bone thinner than any sub-step (a grazing ray on a thin table) is found however thin,
// and a field that only touches the isovalue gives no hit. No texture fetch after the corners:
// the root is polished on the cubic itself.

// A voxel's scalar, normalised like trephine_scalar (texel centres are the voxels).
float trephine_voxel(ivec3 i)
{
  return texelFetch(in_volume[0], i, 0).r * in_volume_scale[0].r + in_volume_bias[0].r;
}

// f(s) = c.x + c.y s + c.z s^2 + c.w s^3
float trephine_cubicAt(vec4 c, float s) { return ((c.w * s + c.z) * s + c.y) * s + c.x; }

// The cubic of the trilinear field of the cell whose corner 0 is `cell`, along p(u) = p0 + u d
// (index space, p0 relative to `cell`). The caller takes p0 where the ray enters the cell and d
// to where it leaves (u in [0, 1]), so the coefficients stay of the order of the values. `range`:
// the corners' smallest and largest value (the trilinear field lies between them).
vec4 trephine_cellCubic(ivec3 cell, vec3 p0, vec3 d, out vec2 range)
{
  vec4 r = vec4(0.0);
  range = vec2(1e30, -1e30);
  for (int c = 0; c < 8; ++c)
  {
    ivec3 o = ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
    float v = trephine_voxel(cell + o);
    range = vec2(min(range.x, v), max(range.y, v));
    // Per axis the weight is (bit ? x : 1 - x), linear in s: a + b s.
    vec3 a = mix(vec3(1.0) - p0, p0, vec3(o));
    vec3 b = mix(-d, d, vec3(o));
    float k0 = a.x * a.y * a.z;
    float k1 = b.x * a.y * a.z + a.x * b.y * a.z + a.x * a.y * b.z;
    float k2 = a.x * b.y * b.z + b.x * a.y * b.z + b.x * b.y * a.z;
    float k3 = b.x * b.y * b.z;
    r += v * vec4(k0, k1, k2, k3);
  }
  return r;
}

// The first s in [s0, s1] where f crosses 0 going away from the side `side` (-1: f is below 0
// where the search starts, +1: above; the caller knows which isovalue it looks for). The interval
// is cut at the cubic's extrema; the first monotonic piece whose ends straddle 0 is polished by
// regula falsi with the Illinois fix.
bool trephine_cubicRoot(vec4 c, float side, float s0, float s1, out float sHit)
{
  sHit = s1;
  float cuts[4];
  cuts[0] = s0; cuts[1] = s1; cuts[2] = s1; cuts[3] = s1;
  int n = 1;
  float A = 3.0 * c.w, B = 2.0 * c.z, C = c.y;
  float scale = abs(c.x) + abs(c.y) + abs(c.z) + abs(c.w) + 1e-20;
  if (abs(A) > 1e-7 * scale)
  {
    float disc = B * B - 4.0 * A * C;
    if (disc >= 0.0)
    {
      float q = -0.5 * (B + (B >= 0.0 ? sqrt(disc) : -sqrt(disc)));
      float r1 = q / A;
      float r2 = abs(q) > 1e-30 ? C / q : r1;
      float e1 = min(r1, r2), e2 = max(r1, r2);
      if (e1 > s0 && e1 < s1) cuts[n++] = e1;
      if (e2 > s0 && e2 < s1 && e2 > cuts[n - 1]) cuts[n++] = e2;
    }
  }
  else if (abs(B) > 1e-7 * scale)
  {
    float e1 = -C / B;
    if (e1 > s0 && e1 < s1) cuts[n++] = e1;
  }
  cuts[n] = s1;
  float a = s0;
  // Where the search starts the field is on the caller's side (a value a rounding error past
  // the isovalue counts as on it).
  float fa = side < 0.0 ? min(trephine_cubicAt(c, s0), -1e-7) : max(trephine_cubicAt(c, s0), 1e-7);
  for (int i = 1; i <= 3; ++i)
  {
    if (i > n) break;
    float b = cuts[i];
    float fb = trephine_cubicAt(c, b);
    // Within 1e-4 of the normalised range (0.4 HU on the default CT) of the isovalue counts as on
    // the starting side: a field that only touches the isovalue is not crossed whatever the
    // rounding (the texture's values and the isovalue are normalised apart: measured 1e-5..3e-5).
    if (fa * fb < 0.0 && abs(fb) > 1e-4)
    {
      float lo = a, flo = fa, hi = b, fhi = fb;
      int kept = 0;
      for (int k = 0; k < 12; ++k)
      {
        float m = (lo * fhi - hi * flo) / (fhi - flo);
        if (!(m > lo && m < hi)) m = 0.5 * (lo + hi);
        float fm = trephine_cubicAt(c, m);
        if (fm == 0.0) { sHit = m; return true; }
        if ((fm < 0.0) == (fhi < 0.0)) { hi = m; fhi = fm; if (kept == -1) flo *= 0.5; kept = -1; }
        else { lo = m; flo = fm; if (kept == 1) fhi *= 0.5; kept = 1; }
      }
      sHit = clamp((lo * fhi - hi * flo) / (fhi - flo), lo, hi);
      return true;
    }
    a = b;
    fa = abs(fb) > 1e-4 ? fb : (fa < 0.0 ? -1e-7 : 1e-7); // a touch keeps the side
  }
  return false;
}

// A 3D DDA (Amanatides & Woo) over a grid of n cells B voxels wide (voxel index space) along
// q(u) = A + u D, u in [0, 1]: the cells, the crossings of their faces (tNext) and the face
// spacing (tDelta) per axis. Shared by the cells, the bricks and the macro bricks.
void trephine_ddaStart(vec3 A, vec3 D, float B, ivec3 n, out ivec3 cell, out ivec3 stepDir, out vec3 tNext, out vec3 tDelta)
{
  cell = clamp(ivec3(floor(A / B)), ivec3(0), n - 1);
  stepDir = ivec3(sign(D));
  for (int k = 0; k < 3; ++k)
  {
    if (D[k] > 1e-12) { tNext[k] = (B * float(cell[k] + 1) - A[k]) / D[k]; tDelta[k] = B / D[k]; }
    else if (D[k] < -1e-12) { tNext[k] = (B * float(cell[k]) - A[k]) / D[k]; tDelta[k] = -B / D[k]; }
    else { tNext[k] = 2.0; tDelta[k] = 2.0; stepDir[k] = 0; }
  }
}

// Where the ray leaves the current cell (u, at most 1).
float trephine_ddaExit(float u, vec3 tNext) { return max(u, min(min(tNext.x, tNext.y), min(tNext.z, 1.0))); }

// Into the next cell; false when that leaves the grid.
bool trephine_ddaNext(inout ivec3 cell, ivec3 stepDir, inout vec3 tNext, vec3 tDelta, ivec3 n)
{
  int axis = tNext.x <= tNext.y && tNext.x <= tNext.z ? 0 : (tNext.y <= tNext.z ? 1 : 2);
  cell[axis] += stepDir[axis];
  if (cell[axis] < 0 || cell[axis] >= n[axis]) return false;
  tNext[axis] += tDelta[axis];
  return true;
}

// Exact crossings along the segment a0 -> b0 (texture coordinates): walk the cells it crosses
// (3D DDA in voxel index space) and solve each cell's cubic for the first crossing of either
// isovalue around the current interval; a cell whose corners all lie inside the interval cannot
// hold one (the trilinear field lies between its corners' values) and is passed at once.
void trephine_exactWalk(vec3 a0, vec3 b0, inout int initialIndex, float normValues[TREPHINE_NISO + 2])
{
  vec3 A = a0 * trephine_volumeDims - 0.5;
  vec3 D = b0 * trephine_volumeDims - 0.5 - A;
  ivec3 nCells = ivec3(trephine_volumeDims) - 1;
  ivec3 cell, stepDir;
  vec3 tNext, tDelta;
  trephine_ddaStart(A, D, 1.0, nCells, cell, stepDir, tNext, tDelta);
  float s = 0.0;
  for (int guard = 0; guard < 96; ++guard)
  {
    float sExit = trephine_ddaExit(s, tNext);
    // The cubic over this cell's stretch of the step only (u in [0, 1]: s to sExit).
    float len = max(sExit - s, 1e-12);
    vec2 corners;
    vec4 cub = trephine_cellCubic(cell, A + s * D - vec3(cell), len * D, corners);
    float sCell = s;
    int i0 = clamp(initialIndex, 0, TREPHINE_NISO);
    bool inside = corners.x > normValues[i0] && corners.y < normValues[i0 + 1];
    for (int k = 0; k < TREPHINE_NISO && !inside; ++k)
    {
      int idx = clamp(initialIndex, 0, TREPHINE_NISO);
      float up = normValues[idx + 1], lo = normValues[idx];
      float sUp, sLo;
      float u0 = (s - sCell) / len;
      bool hu = trephine_cubicRoot(cub - vec4(up, 0.0, 0.0, 0.0), -1.0, u0, 1.0, sUp);
      bool hl = trephine_cubicRoot(cub - vec4(lo, 0.0, 0.0, 0.0), 1.0, u0, 1.0, sLo);
      if (!hu && !hl) break;
      float iso;
      int next;
      if (hu && (!hl || sUp <= sLo)) { s = sCell + sUp * len; iso = up; next = idx + 1; }
      else { s = sCell + sLo * len; iso = lo; next = idx - 1; }
      trephine_compositeCrossing(mix(a0, b0, s), iso);
      initialIndex = next;
      if (g_fragColor.a > g_opacityThreshold) break;
    }
    if (g_fragColor.a > g_opacityThreshold || sExit >= 1.0) break;
    s = sExit;
    if (!trephine_ddaNext(cell, stepDir, tNext, tDelta, nCells)) break;
  }
}

// One step of the refined isosurface: the segment from a0 (value va0) to b0 (value vb0), texture
// coordinates. Crossings of the isovalues (normValues, the current interval `initialIndex`) are
// found — exactly cell by cell, or in sub-steps, where the bricks say one may lie — refined and
// composited. The ray's steps call it, and once more for the tail from the last step to where
// the ray ends (else a surface within the last partial step is lost: silhouettes at the
// volume's far faces).
void trephine_isoSegment(vec3 a0, float va0, vec3 b0, float vb0, inout int initialIndex, float normValues[TREPHINE_NISO + 2])
{
      {
        // The common case first, cheaply: no crossing at this sample, and (sub-stepping) none
        // possible in this brick's neighbourhood.
        int i0 = clamp(initialIndex, 0, TREPHINE_NISO);
        bool crossing = vb0 > normValues[i0 + 1] || vb0 < normValues[i0];
        if (!crossing && (trephine_fineSteps > 1 || trephine_exactCells == 1))
          crossing = trephine_mayCross(b0, normValues[i0], normValues[i0 + 1]);
        if (crossing && trephine_exactCells == 1)
        {
          trephine_exactWalk(a0, b0, initialIndex, normValues);
        }
        else if (crossing)
        {
        // Where a crossing may be near, walk this step in sub-steps (thin bone is not skipped);
        // elsewhere the step is taken whole.
        vec3 a = a0;
        float va = va0;
        for (int j = 1; j <= trephine_fineSteps; ++j)
        {
          vec3 b = j == trephine_fineSteps ? b0 : mix(a0, b0, float(j) / float(trephine_fineSteps));
          float vb = j == trephine_fineSteps ? vb0 : trephine_scalar(b);
          for (int k = 0; k < TREPHINE_NISO; ++k)
          {
            int idx = clamp(initialIndex, 0, TREPHINE_NISO);
            float iso;
            int next;
            if (vb > normValues[idx + 1]) { iso = normValues[idx + 1]; next = idx + 1; }
            else if (vb < normValues[idx]) { iso = normValues[idx]; next = idx - 1; }
            else break;
            trephine_compositeCrossing(trephine_refine(a, va, b, vb, iso), iso);
            initialIndex = next;
            if (g_fragColor.a > g_opacityThreshold) break;
          }
          if (g_fragColor.a > g_opacityThreshold) break;
          a = b;
          va = vb;
        }
        }
      }
}

// The fine level of the whole-ray traversal: a 3D DDA over the bricks (4³ voxels) from p0 to p1
// (texture coordinates); a brick whose value range (its cells' corners, not dilated) lies inside
// the current isovalue interval holds no crossing and is passed in one step, the others are
// walked cell by cell (trephine_exactWalk).
void trephine_brickWalk(vec3 p0, vec3 p1, inout int initialIndex, float normValues[TREPHINE_NISO + 2])
{
  vec3 A = p0 * trephine_volumeDims - 0.5;
  vec3 D = p1 * trephine_volumeDims - 0.5 - A;
  ivec3 nb = ivec3(trephine_brickDims);
  ivec3 brick, stepDir;
  vec3 tNext, tDelta;
  trephine_ddaStart(A, D, 4.0, nb, brick, stepDir, tNext, tDelta); // voxels per brick edge (kBrickSize)
  vec2 r = in_scalarsRange[0];
  float u = 0.0;
  for (int guard = 0; guard < 4096; ++guard)
  {
    float uExit = trephine_ddaExit(u, tNext);
    vec2 mm = (texelFetch(trephine_rawBricks, brick, 0).rg - vec2(r.x)) / (r.y - r.x);
    int i0 = clamp(initialIndex, 0, TREPHINE_NISO);
    if (mm.y >= normValues[i0 + 1] || mm.x <= normValues[i0])
    {
      trephine_exactWalk(mix(p0, p1, u), mix(p0, p1, uExit), initialIndex, normValues);
      if (g_fragColor.a > g_opacityThreshold) break;
    }
    if (uExit >= 1.0) break;
    u = uExit;
    if (!trephine_ddaNext(brick, stepDir, tNext, tDelta, nb)) break;
  }
}

// The whole ray at once (exact crossings, `trephine_wholeRay`): a 3D DDA over the macro bricks
// (4³ bricks, 16³ voxels) from p0 to p1 (texture coordinates); a macro brick whose range lies
// inside the current isovalue interval is passed in one step, the others are walked brick by
// brick (trephine_brickWalk) and cell by cell. Independent of the sample distance: what the
// per-step march finds only where its steps land, this finds everywhere.
void trephine_isoRay(vec3 p0, vec3 p1, inout int initialIndex, float normValues[TREPHINE_NISO + 2])
{
  vec3 A = p0 * trephine_volumeDims - 0.5;
  vec3 D = p1 * trephine_volumeDims - 0.5 - A;
  ivec3 nb = ivec3(trephine_macroDims);
  ivec3 brick, stepDir;
  vec3 tNext, tDelta;
  trephine_ddaStart(A, D, 16.0, nb, brick, stepDir, tNext, tDelta); // voxels per macro-brick edge (kBrickSize x MacroSize)
  vec2 r = in_scalarsRange[0];
  float u = 0.0;
  for (int guard = 0; guard < 4096; ++guard)
  {
    float uExit = trephine_ddaExit(u, tNext);
    vec2 mm = (texelFetch(trephine_macroBricks, brick, 0).rg - vec2(r.x)) / (r.y - r.x);
    int i0 = clamp(initialIndex, 0, TREPHINE_NISO);
    if (mm.y >= normValues[i0 + 1] || mm.x <= normValues[i0])
    {
      trephine_brickWalk(mix(p0, p1, u), mix(p0, p1, uExit), initialIndex, normValues);
      if (g_fragColor.a > g_opacityThreshold) break;
    }
    if (uExit >= 1.0) break;
    u = uExit;
    if (!trephine_ddaNext(brick, stepDir, tNext, tDelta, nb)) break;
  }
}
