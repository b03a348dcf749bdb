    // Trephine (resources/shaders/trephine_iso_impl.glsl): direct volumetric isosurfaces with
    // intersection refinement (reference Alg. A.1, Eq. 3.6-3.7), in place of VTK's isosurface
    // shading. Steps whose brick neighbourhood cannot hold a crossing are taken whole; the others
    // are walked in sub-steps. Each crossing of an isovalue is refined between the two samples
    // around it,
    // shaded with the gradient at the refined point, lit by the received shadow, composited with
    // the isovalue's opacity; the first hit that makes the pixel opaque gives the depth. With
    // exact crossings the flagged steps are solved cell by cell instead of sub-stepped.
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
        if (!crossing && (trephine_fineSteps > 1 || trephine_exactCells == 1))
          crossing = trephine_mayCross(g_dataPos, l_normValues[i0], l_normValues[i0 + 1]);
        if (crossing && trephine_exactCells == 1)
        {
        // Exact: walk the cells this step crosses (3D DDA in voxel index space) and solve each
        // cell's cubic for the first crossing of either isovalue around the current interval.
        vec3 A = trephine_prevPos * trephine_volumeDims - 0.5;
        vec3 D = g_dataPos * trephine_volumeDims - 0.5 - A;
        ivec3 hiCell = ivec3(trephine_volumeDims) - 2;
        ivec3 cell = clamp(ivec3(floor(A)), ivec3(0), hiCell);
        ivec3 stepDir = ivec3(sign(D));
        vec3 tNext, tDelta;
        for (int k = 0; k < 3; ++k)
        {
          if (D[k] > 1e-12) { tNext[k] = (float(cell[k] + 1) - A[k]) / D[k]; tDelta[k] = 1.0 / D[k]; }
          else if (D[k] < -1e-12) { tNext[k] = (float(cell[k]) - A[k]) / D[k]; tDelta[k] = -1.0 / D[k]; }
          else { tNext[k] = 2.0; tDelta[k] = 2.0; stepDir[k] = 0; }
        }
        float s = 0.0;
        for (int guard = 0; guard < 96; ++guard)
        {
          float sExit = max(s, min(min(tNext.x, tNext.y), min(tNext.z, 1.0)));
          // The cubic over this cell's stretch of the step only (u in [0, 1]: s to sExit).
          float len = max(sExit - s, 1e-12);
          vec4 cub = trephine_cellCubic(cell, A + s * D - vec3(cell), len * D);
          float sCell = s;
          for (int k = 0; k < TREPHINE_NISO; ++k)
          {
            int idx = clamp(l_initialIndex, 0, TREPHINE_NISO);
            float up = l_normValues[idx + 1], lo = l_normValues[idx];
            float sUp, sLo;
            float u0 = (s - sCell) / len;
            bool hu = trephine_cubicRoot(cub - vec4(up, 0.0, 0.0, 0.0), -1.0, u0, 1.0, sUp);
            bool hl = trephine_cubicRoot(cub - vec4(lo, 0.0, 0.0, 0.0), 1.0, u0, 1.0, sLo);
            if (!hu && !hl) break;
            float iso;
            int next;
            if (hu && (!hl || sUp <= sLo)) { s = sCell + sUp * len; iso = up; next = idx + 1; }
            else { s = sCell + sLo * len; iso = lo; next = idx - 1; }
            trephine_compositeCrossing(mix(trephine_prevPos, g_dataPos, s), iso);
            l_initialIndex = next;
            if (g_fragColor.a > g_opacityThreshold) break;
          }
          if (g_fragColor.a > g_opacityThreshold || sExit >= 1.0) break;
          s = sExit;
          int axis = tNext.x <= tNext.y && tNext.x <= tNext.z ? 0 : (tNext.y <= tNext.z ? 1 : 2);
          cell[axis] += stepDir[axis];
          if (cell[axis] < 0 || cell[axis] > hiCell[axis]) break;
          tNext[axis] += tDelta[axis];
        }
        }
        else if (crossing)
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
            trephine_compositeCrossing(trephine_refine(a, va, b, vb, iso), iso);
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
