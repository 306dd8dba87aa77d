// Koschmieder fog, L' = L T + L_fog (1 - T) with T = exp(-beta d), folded into the shading
// passes (road, sky and ground) under the FOG variant: each knows its fragment's distance, and
// a separate full-screen pass that reads and blends the RGBA32F target measured 12.5 ms at
// 1280x1024 on llvmpipe (2x a full-screen shading pass), against about 13 % of a frame here.
// Without fog the code is not compiled in.
vec3 apply_fog(vec3 L, float d) {
#ifdef ROADLUX_FOG
  float T = exp(-fog.x * d);
  return L * T + fog_L.rgb * (1.0 - T);
#else
  return L;
#endif
}
