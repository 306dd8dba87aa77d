in vec2 v_ndc;
layout(location = 0) out vec4 out_color;  // sRGB-encoded display value

layout(binding = 0) uniform sampler2D u_hdr;  // cd/m2

// ACES filmic curve, Narkowicz 2015 fit.
vec3 aces(vec3 x) {
  return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

vec3 srgb_oetf(vec3 c) {
  return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

void main() {
  vec3 L = texelFetch(u_hdr, ivec2(gl_FragCoord.xy), 0).rgb;
#if defined(ROADLUX_GLARE) || defined(ROADLUX_HEADLAMP_AIRLIGHT)
  L += vec3(late_luminance(v_ndc));  // late_add.glsl: what the frame left to add (Renderer::render)
#endif
  out_color = vec4(srgb_oetf(aces(L * display.x)), 1.0);
}
