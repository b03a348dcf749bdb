    // Trephine (resources/shaders/trephine_iso_impl.glsl): direct volumetric isosurfaces with
    // intersection refinement (reference Alg. A.1, Eq. 3.6-3.7), in place of VTK's isosurface
    // shading. Steps whose brick neighbourhood cannot hold a crossing are taken whole; the others
    // are walked in sub-steps. Each crossing of an isovalue is refined between the two samples
    // around it,
    // shaded with the gradient at the refined point, lit by the received shadow, composited with
    // the isovalue's opacity; the first hit that makes the pixel opaque gives the depth. With
    // exact crossings the flagged steps are solved cell by cell instead of sub-stepped; with the
    // whole-ray traversal the first step walks the entire ray through the brick grid instead.
    if (!g_skip && trephine_wholeRay == 1)
    {
      // Exact crossings over the whole ray at once, through the brick grid, from where the ray
      // enters (the box face or a clipping plane) to where it ends (the far face, a clipping
      // plane or the opaque geometry in front); VTK's loop then ends after this first step.
      vec3 p0 = g_dataPos - g_rayJitter;
      l_initialIndex = findIsoSurfaceIndex(trephine_scalar(p0), l_normValues);
      trephine_isoRay(p0, g_terminatePos, l_initialIndex, l_normValues);
      g_exit = true;
    }
    else if (!g_skip)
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
      trephine_isoSegment(trephine_prevPos, trephine_prevValue, g_dataPos, v, l_initialIndex, l_normValues);
      trephine_prevPos = g_dataPos;
      trephine_prevValue = v;
    }
