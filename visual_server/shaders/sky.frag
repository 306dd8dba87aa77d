in vec2 v_ndc;
layout(location = 0) out vec4 out_luminance;  // cd/m2

uniform vec3 u_ground_luminance;  // cd/m2 of the far ground, below the horizon

// Angular radius of the sun, 0.2666 deg.
const float kSunRadius = 0.004653;

void main() {
  vec4 p = eyedir_from_clip * vec4(v_ndc, 1.0, 1.0);  // a point on the near plane
  vec3 dir = normalize(p.xyz / p.w);
  vec3 L;
  float d;
  if (dir.z >= 0.0) {
    L = sky_luminance(dir);
    float c = dot(dir, sun_dir.xyz);
    // The solar disc: E_perp spread over its solid angle (about 1.9e9 cd/m2 at noon). A disc
    // smaller than a pixel would fall between pixel centres and vanish; it is widened to one
    // pixel's radius with its luminance lowered to match, so it always carries E_perp.
    float r = max(kSunRadius, view.x);
    if (c > cos(r)) L += sun_E.rgb / (2.0 * kPi * (1.0 - cos(r)));
    // A faint aureole so that the sun reads as bright when the disc is under a pixel.
    L += sun_E.rgb * 0.02 * exp(-acos(clamp(c, -1.0, 1.0)) / 0.05);
    d = fog.y / max(dir.z, 1e-3);  // path through the fog layer
  } else {
    L = u_ground_luminance;
    d = 1e9;
  }
  out_luminance = vec4(apply_fog(L, d), 1.0);
}
