    // Trephine (resources/shaders/trephine_iso_impl.glsl): direct volumetric isosurfaces with
    // intersection refinement (reference Alg. A.1, Eq. 3.6-3.7), in place of VTK's isosurface
    // shading. Each crossing of an isovalue is refined between the previous and this sample,
    // shaded with the gradient at the refined point, lit by the received shadow, composited with
    // the isovalue's opacity; the first hit that makes the pixel opaque gives the depth.
    if (!g_skip)
    {
      float v = trephine_scalar(g_dataPos);
      if (g_currentT == 0)
      {
        l_initialIndex = findIsoSurfaceIndex(v, l_normValues);
      }
      else
      {
        for (int k = 0; k < TREPHINE_NISO; ++k)
        {
          int idx = clamp(l_initialIndex, 0, TREPHINE_NISO);
          float iso;
          int next;
          if (v > l_normValues[idx + 1]) { iso = l_normValues[idx + 1]; next = idx + 1; }
          else if (v < l_normValues[idx]) { iso = l_normValues[idx]; next = idx - 1; }
          else break;
          vec3 p = trephine_refine(trephine_prevPos, trephine_prevValue, g_dataPos, v, iso);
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
      }
      trephine_prevPos = g_dataPos;
      trephine_prevValue = v;
    }
