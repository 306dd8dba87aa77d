// Adds the glare veil's far part (glare.frag, reduced resolution with a margin of one texel
// a side, so that every pixel interpolates between texel centres) to the HDR colour,
// bilinearly upsampled (additive blend); uv_from_ndc maps the frame's NDC to the texture.
// Under HEADLAMP_AIRLIGHT the lamps' airlight too (airlight_composite.frag's sum), so that
// a night in fog blends into the float target once: on llvmpipe a full-screen blend of
// 1280x1024 costs 5-6 ms.
in vec2 v_ndc;
layout(binding = 8) uniform sampler2D veil_far_pass;
#ifdef ROADLUX_HEADLAMP_AIRLIGHT
layout(binding = 9) uniform sampler2D airlight_pass;
#endif
layout(location = 0) uniform vec4 uv_from_ndc;
layout(location = 0) out vec4 out_luminance;
void main() {
  float L = texture(veil_far_pass, v_ndc * uv_from_ndc.xy + uv_from_ndc.zw).r;
#ifdef ROADLUX_HEADLAMP_AIRLIGHT
  L += texture(airlight_pass, v_ndc * 0.5 + 0.5).r;
#endif
  out_luminance = vec4(vec3(L), 0.0);
}
