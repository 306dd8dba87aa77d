// The near part of one source's veil (glare.glsl) at full resolution, and the source's own
// image: its luminance in its pixel (a lamp is far smaller than a pixel: L = I T / (d^2
// Omega_pixel)). Added (additive blend); an occluded source (E = 0) adds nothing.
in vec3 v_ray;
flat in int v_source;
layout(std430, binding = 0) readonly buffer GlareVisible { float glare_visible_E[]; };
layout(location = 0) out vec4 out_luminance;  // cd/m2, added

void main() {
  float E = glare_visible_E[v_source];
  vec4 a = glare_sources[3 * v_source], b = glare_sources[3 * v_source + 1];
  float L = E * veil_near(veil_angle(normalize(v_ray), a.xyz));
  if (ivec2(gl_FragCoord.xy) == ivec2(b.xy) && E > 0.0) L += b.w;
  out_luminance = vec4(vec3(L), 0.0);
}
