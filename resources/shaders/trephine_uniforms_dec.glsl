// Trephine (resources/shaders/trephine_uniforms_dec.glsl): the uniforms of our extension of
// VTK's GPU ray caster. Replaces the custom-uniforms declaration tag, so VTK sets these by name from the
// shader property's custom uniforms (the sampler through its texture unit) without declaring them.
uniform float trephine_jitter;           // jitter of the ray start, in steps (0: none, 1: one step)
uniform int trephine_refineIterations;   // secant/bisection iterations of reference Eq. 3.6-3.7
uniform int trephine_writeDepth;         // 1: the first opaque hit writes gl_FragDepth
uniform int trephine_shadowMode;         // 0 none, 1 hard, 2 soft (filtered)
uniform sampler2D trephine_shadowMap;    // light-space depth of the shadow casters
uniform mat4 trephine_shadowMatrix;      // world -> shadow map [0,1]^3
uniform float trephine_shadowBias;       // in shadow-map depth units
uniform float trephine_softOffset;       // soft shadows: tap spacing, texels
uniform float trephine_shadowTexel;      // 1 / shadow-map resolution
uniform float trephine_shadowStrength;   // 1: no direct light in shadow, 0: no shadow
uniform int trephine_fineSteps;          // sub-steps per step where a brick may hold a crossing
uniform int trephine_useBricks;          // 1: skip steps whose brick neighbourhood holds no crossing
uniform sampler3D trephine_bricks;       // per brick (dilated by one): min, max raw scalar
uniform vec3 trephine_brickScale;        // texture coordinate -> brick texture coordinate
uniform vec3 trephine_brickOffset;
uniform int trephine_exactCells;         // 1: flagged steps solved exactly cell by cell (no sub-steps)
uniform int trephine_wholeRay;           // 1: exact crossings along the whole ray through the brick grid
uniform sampler3D trephine_rawBricks;    // per brick (not dilated): min, max raw scalar over its cells' corners
uniform vec3 trephine_brickDims;         // bricks per axis
uniform sampler3D trephine_macroBricks;  // per macro brick (4³ bricks): min, max raw scalar of its bricks
uniform vec3 trephine_macroDims;         // macro bricks per axis
uniform vec3 trephine_volumeDims;        // voxels per axis of the (single-block) volume texture
uniform int trephine_styles;             // 1: lit-sphere styles shade the samples (stylefx)
uniform sampler3D trephine_styleMaps;    // the styles' sphere maps, one per layer (premultiplied RGBA, row 0 on top)
uniform sampler2D trephine_styleTable;   // scalar -> (style A, style B, weight of B, opacity per voxel)
uniform vec4 trephine_styleRange;        // table lo, hi (raw scalar units), table size, map size
uniform vec2 trephine_styleEmphasis;     // FVR: opacity x smoothstep(x, y, |gradient| per voxel); y <= x: off
uniform mat3 trephine_gradientToEye;     // index-space gradient -> eye-space gradient
uniform int trephine_singleBlock;        // 1: the volume is one texture block (texelFetch addresses it)
uniform int trephine_isoTail;            // 1: the isosurface's last partial step is searched too
