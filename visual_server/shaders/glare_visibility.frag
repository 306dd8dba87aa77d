// Which glare sources are visible (GLARE variant), once a frame: drawn over a 1-pixel-high
// viewport as wide as the sources, fragment i reads the depth at source i's pixel and stores
// E_eye if nothing nearer covers the lamp (reversed-Z: larger is nearer), else 0. The veil
// pass then reads one number per source instead of a depth texel per source and pixel.
layout(binding = 6) uniform sampler2D scene_depth;
layout(std430, binding = 0) writeonly buffer GlareVisible { float glare_visible_E[]; };
layout(location = 0) out vec4 out_unused;
void main() {
  int i = int(gl_FragCoord.x);
  if (i >= int(glare_params.x + 0.5)) discard;
  vec4 a = glare_sources[3 * i];
  vec4 b = glare_sources[3 * i + 1];
  float stored = texelFetch(scene_depth, ivec2(b.xy), 0).r;
  glare_visible_E[i] = stored > b.z * (1.0 + 1e-4) ? 0.0 : a.w;
  out_unused = vec4(0.0);
}
