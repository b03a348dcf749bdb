  // Trephine (resources/shaders/trephine_depth_init.glsl): what the depth buffer holds here.
  trephine_sceneDepth = l_depthValue.x;
  trephine_depth = trephine_sceneDepth;
