  // Trephine (resources/shaders/trephine_depth_exit.glsl): the refined surface's depth, so that
  // polygons and the brain ray caster drawn later composite against it; elsewhere unchanged.
  gl_FragDepth = trephine_writeDepth == 1 ? trephine_depth : gl_FragCoord.z;
