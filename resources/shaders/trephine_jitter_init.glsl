  // Trephine (resources/shaders/trephine_jitter_init.glsl): stochastic jittering of the ray start
  // along the ray, by up to trephine_jitter steps (VTK starts one step in; we start 1 - j*u in).
  if (trephine_jitter > 0.0)
  {
    g_rayOrigin -= g_rayJitter;
    g_rayJitter = g_dirStep * (1.0 - trephine_jitter * trephine_noise(gl_FragCoord.xy));
    g_rayOrigin += g_rayJitter;
  }
