// The sky above the horizon, drawn only where the road left the depth buffer empty (depth test
// GEQUAL against the cleared 0 = infinitely far) and clipped to dir.z >= 0 (fullscreen.vert):
// each pixel is shaded once. Sky rays cross a fog layer of depth fog.y.
in vec2 v_ndc;
in vec3 v_ray;
layout(location = 0) out vec4 out_luminance;  // cd/m2

void main() {
  vec3 dir = normalize(v_ray);
  vec3 L = sky_luminance(dir);
  float c = dot(dir, sun_dir.xyz);
  // The solar disc: E_perp spread over its solid angle (about 1.9e9 cd/m2 at noon). A disc
  // smaller than a pixel would fall between pixel centres and vanish; it is widened to one
  // pixel's radius with its luminance lowered to match, so it always carries E_perp
  // (sun_disc, from the CPU).
  if (c > sun_disc.x) L += sun_E.rgb * sun_disc.y;
  // A faint aureole so that the sun reads as bright when the disc is under a pixel. Beyond
  // 0.5 rad it is below exp(-10) of its peak, under 1e-4 of the sky: not evaluated there.
  if (c > sun_disc.z) L += sun_E.rgb * 0.02 * exp(-acos(min(c, 1.0)) / 0.05);
  out_luminance = vec4(apply_fog(L, fog.y / max(dir.z, 1e-3), dir), 1.0);
}
