// Disability glare (GLARE variant): the CIE 146:2002 general disability glare equation's
// veiling luminance of every visible source, added per pixel before tone mapping (additive
// blend), and each source's own image: its luminance in its pixel (a lamp is far smaller than
// a pixel: L = I T / (d^2 Omega_pixel)). Occluded sources have E = 0 in GlareVisible
// (glare_visibility.frag, drawn just before).
in vec2 v_ndc;
in vec3 v_ray;
layout(std430, binding = 0) readonly buffer GlareVisible { float glare_visible_E[]; };
layout(location = 0) out vec4 out_luminance;  // cd/m2, added

void main() {
  vec3 dir = normalize(v_ray);
  ivec2 here = ivec2(gl_FragCoord.xy);
  float L = 0.0;
  int n = int(glare_params.x + 0.5);
  for (int i = 0; i < n; ++i) {
    float E = glare_visible_E[i];
    if (E <= 0.0) continue;  // something nearer covers the lamp
    vec4 a = glare_sources[2 * i];
    // The angle by 2 asin(|a - b| / 2): exact in float down to the 0.1 deg the equation starts at.
    float theta = 2.0 * asin(min(0.5 * length(dir - a.xyz), 1.0)) * kDegPerRad;
    if (theta <= 100.0) {
      theta = max(theta, 0.1);
      L += E * (10.0 / (theta * theta * theta) + (5.0 / (theta * theta) + 0.1 * glare_params.z / theta) * glare_params.y +
                  0.0025 * glare_params.z);
    }
    vec4 b = glare_sources[2 * i + 1];
    if (here == ivec2(b.xy)) L += b.w;
  }
  out_luminance = vec4(vec3(L), 0.0);
}
