// Koschmieder fog, L' = L T + L_fog (1 - T) with T = exp(-beta d), folded into the shading
// passes (road, sky and ground) under the FOG variant: each knows its fragment's distance, and
// a separate full-screen pass that reads and blends the RGBA32F target measured 12.5 ms at
// 1280x1024 on llvmpipe (2x a full-screen shading pass), against about 13 % of a frame here.
// Without fog the code is not compiled in.
#ifdef ROADLUX_HEADLAMP_AIRLIGHT
// The analytic single scattering of point lamps (Sun et al. 2005; airlight.hpp derives it and
// its CPU twin is tested against quadrature): the traffic lamps, each taken as isotropic with
// its intensity towards the eye. The ego beams point away from the eye and are ray-marched
// through their intensity tables instead. Both are evaluated by the reduced-resolution
// airlight pass (airlight_march.frag): airlight is smooth, and per full-resolution pixel in
// the road and sky shaders 8 traffic lamps cost 100 ms a frame at 1280x1024 on llvmpipe.
layout(binding = 7) uniform sampler2D airlight_table;  // G = (1 + u) F(u, v) over (u / (1 + u), v / (pi / 2))

float airlight_F(float u, float v) {
  vec2 n = vec2(textureSize(airlight_table, 0));
  vec2 st = vec2(u / (1.0 + u), clamp(v / (0.5 * kPi), 0.0, 1.0));
  return texture(airlight_table, (st * (n - 1.0) + 0.5) / n).r / (1.0 + u);
}

// Along the unit view ray dir, to distance ray_len (a surface; the fog layer's exit for the sky).
float lamp_airlight(vec3 dir, float ray_len) {
  float beta = fog.x;
  float L = 0.0;
  int count = int(lamp_count.x + 0.5);
  for (int i = 0; i < count; ++i) {
    if (lamp_data[4 * i + 3].w > 0.5) continue;  // an ego lamp: marched
    vec3 s = lamp_data[4 * i].xyz;
    float D = length(s);
    float cos_g = dot(dir, s) / D;
    float sin_g = length(cross(dir, s)) / D;
    float T = beta * D;
    if (-T * cos_g > 60.0) continue;  // behind it in thick fog: below exp(-60)
    float h = max(D * sin_g, 1e-3);
    float I0 = lamp_data[4 * i + 2].w;
    float A1 = T * sin_g;
    float A0 = beta * beta * I0 * exp(-T * cos_g) / (2.0 * kPi * max(T * sin_g, 1e-12));
    float xi_vp = 0.25 * kPi + 0.5 * atan((ray_len - D * cos_g) / h);
    float a = A0 * (airlight_F(A1, xi_vp) - airlight_F(A1, 0.5 * atan(sin_g, cos_g)));
    // The difference loses its digits behind the lamp in thick fog: held to the bound
    // beta I0 exp(-T) / (4 h) (airlight.cpp).
    L += clamp(a, 0.0, beta * I0 * exp(-T) / (4.0 * h));
  }
  return L;
}
#endif

// dir: the unit view ray, d: the distance along it (the lamps' airlight is the airlight
// pass's: airlight_march.frag).
vec3 apply_fog(vec3 L, float d, vec3 dir) {
#ifdef ROADLUX_FOG
  float T = exp(-fog.x * d);
  return L * T + fog_L.rgb * (1.0 - T);
#else
  return L;
#endif
}
