    // Trephine (resources/shaders/trephine_iso_impl.glsl): direct volumetric isosurfaces with
    // intersection refinement (reference Alg. A.1, Eq. 3.6-3.7), in place of VTK's isosurface
    // shading. Steps whose brick neighbourhood cannot hold a crossing are taken whole; the others
    // are walked in sub-steps. Each crossing of an isovalue is refined between the two samples
    // around it,
    // shaded with the gradient at the refined point, lit by the received shadow, composited with
    // the isovalue's opacity; the first hit that makes the pixel opaque gives the depth.
    if (!g_skip)
    {
      float v = trephine_scalar(g_dataPos);
      if (g_currentT == 0)
      {
        // The segment from where the ray enters (the box face or a clipping plane) to this first
        // sample counts too: a surface within the first step is not lost.
        trephine_prevPos = g_dataPos - g_rayJitter;
        trephine_prevValue = trephine_scalar(trephine_prevPos);
        l_initialIndex = findIsoSurfaceIndex(trephine_prevValue, l_normValues);
      }
      {
        // The common case first, cheaply: no crossing at this sample, and (sub-stepping) none
        // possible in this brick's neighbourhood.
        int i0 = clamp(l_initialIndex, 0, TREPHINE_NISO);
        bool crossing = v > l_normValues[i0 + 1] || v < l_normValues[i0];
        if (!crossing && trephine_fineSteps > 1)
          crossing = trephine_mayCross(g_dataPos, l_normValues[i0], l_normValues[i0 + 1]);
        if (crossing)
        {
        // Where a crossing may be near, walk this step in sub-steps (thin bone is not skipped);
        // elsewhere the step is taken whole.
        vec3 a = trephine_prevPos;
        float va = trephine_prevValue;
        for (int j = 1; j <= trephine_fineSteps; ++j)
        {
          vec3 b = j == trephine_fineSteps ? g_dataPos : mix(trephine_prevPos, g_dataPos, float(j) / float(trephine_fineSteps));
          float vb = j == trephine_fineSteps ? v : trephine_scalar(b);
          for (int k = 0; k < TREPHINE_NISO; ++k)
          {
            int idx = clamp(l_initialIndex, 0, TREPHINE_NISO);
            float iso;
            int next;
            if (vb > l_normValues[idx + 1]) { iso = l_normValues[idx + 1]; next = idx + 1; }
            else if (vb < l_normValues[idx]) { iso = l_normValues[idx]; next = idx - 1; }
            else break;
            vec3 p = trephine_refine(a, va, b, vb, iso);
            vec4 vs = vec4(iso);
            vec4 c = trephine_shade(vs, computeOpacity(vs), p);
            c.rgb *= c.a;
            g_fragColor = (1.0 - g_fragColor.a) * c + g_fragColor;
            if (!trephine_hit && g_fragColor.a >= 0.5)
            {
              trephine_hit = true;
              trephine_depth = trephine_windowDepth(p);
            }
            l_initialIndex = next;
            if (g_fragColor.a > g_opacityThreshold) break;
          }
          if (g_fragColor.a > g_opacityThreshold) break;
          a = b;
          va = vb;
        }
        }
      }
      trephine_prevPos = g_dataPos;
      trephine_prevValue = v;
    }
