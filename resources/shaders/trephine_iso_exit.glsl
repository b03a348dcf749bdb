  // Trephine (resources/shaders/trephine_iso_exit.glsl): the refined isosurface's last segment,
  // from the last step to where the ray ends (the volume's far face, a clipping plane or the
  // opaque geometry in front); VTK's loop stops at the last whole step, and a surface in between
  // (a silhouette at the far faces, 3-33 pixels of the default CT at 0.5-4 mm) would be lost.
  if (trephine_isoTail == 1 && trephine_wholeRay == 0 && g_fragColor.a <= g_opacityThreshold &&
      dot(g_terminatePos - trephine_prevPos, g_dirStep) > 0.0)
  {
    trephine_isoSegment(trephine_prevPos, trephine_prevValue, g_terminatePos, trephine_scalar(g_terminatePos), l_initialIndex,
                        l_normValues);
  }
