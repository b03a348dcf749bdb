    // Trephine (resources/shaders/trephine_composite_impl.glsl): VTK's front-to-back compositing
    // of one sample, with the received shadow applied to the direct light.
    if (!g_skip)
    {
      vec4 scalar = vec4(trephine_scalar(g_dataPos));
      g_srcColor = vec4(0.0);
      g_srcColor.a = computeOpacity(scalar);
      if (g_srcColor.a > 0.0)
      {
        g_srcColor = trephine_shade(scalar, g_srcColor.a, g_dataPos);
        g_srcColor.rgb *= g_srcColor.a;
        g_fragColor = (1.0 - g_fragColor.a) * g_srcColor + g_fragColor;
      }
    }
