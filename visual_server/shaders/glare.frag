// Disability glare (GLARE variant): the CIE 146:2002 general disability glare equation's
// veiling luminance of every visible source, added per pixel before tone mapping (additive
// blend), and each source's own image: its luminance in its pixel (a lamp is far smaller than
// a pixel: L = I T / (d^2 Omega_pixel)). A source is visible when nothing in the depth buffer
// at its pixel is nearer than it (reversed-Z: larger is nearer).
in vec2 v_ndc;
in vec3 v_ray;
layout(binding = 6) uniform sampler2D scene_depth;
layout(location = 0) out vec4 out_luminance;  // cd/m2, added

void main() {
  vec3 dir = normalize(v_ray);
  ivec2 here = ivec2(gl_FragCoord.xy);
  float L = 0.0;
  int n = int(glare_params.x + 0.5);
  for (int i = 0; i < n; ++i) {
    vec4 a = glare_sources[2 * i];
    vec4 b = glare_sources[2 * i + 1];
    float stored = texelFetch(scene_depth, ivec2(b.xy), 0).r;
    if (stored > b.z * (1.0 + 1e-4)) continue;  // something nearer covers the lamp
    // The angle by 2 asin(|a - b| / 2): exact in float down to the 0.1 deg the equation starts at.
    float theta = 2.0 * asin(min(0.5 * length(dir - a.xyz), 1.0)) * kDegPerRad;
    if (theta <= 100.0) {
      theta = max(theta, 0.1);
      L += a.w * (10.0 / (theta * theta * theta) + (5.0 / (theta * theta) + 0.1 * glare_params.z / theta) * glare_params.y +
                  0.0025 * glare_params.z);
    }
    if (here == ivec2(b.xy)) L += b.w;
  }
  out_luminance = vec4(vec3(L), 0.0);
}
