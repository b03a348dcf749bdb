    // Trephine (resources/shaders/trephine_styled_impl.glsl): full volume rendering with lit-sphere
    // styles in place of VTK's shading: the style table gives each sample its styles and opacity
    // per voxel of path (corrected for the step), boundary emphasis keeps the styles to where
    // tissue meets tissue, the sphere maps give the colour by the eye-space normal; composited
    // front to back, premultiplied (the CPU twin: takeSample's styled branch).
    if (!g_skip)
    {
      vec4 e = trephine_styleEntry(trephine_raw(trephine_scalar(g_dataPos)));
      if (e.w > 0.0 && e.x >= 0.0)
      {
        float len = length(g_dirStep * trephine_volumeDims);
        float a = 1.0 - pow(max(1.0 - e.w, 0.0), len);
        if (a >= 1e-5)
        {
          vec3 g = trephine_indexGradient(g_dataPos, false);
          if (trephine_styleEmphasis.y > trephine_styleEmphasis.x)
            a *= smoothstep(trephine_styleEmphasis.x, trephine_styleEmphasis.y, length(g));
          if (a >= 1e-5)
            g_fragColor += (1.0 - g_fragColor.a) * a * trephine_styleShade(e, g_dataPos, g);
        }
      }
    }
