// What a night frame adds last, each part drawn at a reduced resolution and upsampled
// bilinearly here: the glare veil's far part (GLARE: glare.frag, with a margin of one texel a
// side, so that every pixel interpolates between texel centres; uv_from_ndc maps the frame's
// NDC to its texture) and the lamps' airlight (HEADLAMP_AIRLIGHT: airlight_march.frag). The
// tone map adds it as it reads each pixel (tonemap.frag), so a shown frame never blends it into
// the float target: on llvmpipe that full-screen blend of 1280x1024 RGBA32F cost 5-6 ms.
// late_add.frag blends it in where the HDR values themselves are read (Renderer::read_linear_rgb).
#ifdef ROADLUX_GLARE
layout(binding = 8) uniform sampler2D veil_far_pass;
layout(location = 0) uniform vec4 uv_from_ndc;
#endif
#ifdef ROADLUX_HEADLAMP_AIRLIGHT
layout(binding = 9) uniform sampler2D airlight_pass;
#endif

float late_luminance(vec2 ndc) {
  float L = 0.0;
#ifdef ROADLUX_GLARE
  L += texture(veil_far_pass, ndc * uv_from_ndc.xy + uv_from_ndc.zw).r;
#endif
#ifdef ROADLUX_HEADLAMP_AIRLIGHT
  L += texture(airlight_pass, ndc * 0.5 + 0.5).r;
#endif
  return L;
}
