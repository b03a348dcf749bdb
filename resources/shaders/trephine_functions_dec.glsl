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
