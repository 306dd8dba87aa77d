// The Phong material: the baseline shading the BTF work is measured against, Lambert plus
// normalised Blinn-Phong under the sun and the sky:
// L = rho/pi * (E_sun cos(theta_i) + E_sky (1 + n_z)/2) + k_s (s + 8)/(8 pi) (n.h)^s E_sun cos(theta_i)
// m0: albedo rgb + specular reflectance k_s; shininess s; n: unit normal; v: unit vector to the eye.
vec3 phong_shade(vec4 m0, float shininess, vec3 n, vec3 v) {
  float cos_i = max(dot(n, sun_dir.xyz), 0.0);
  vec3 L = m0.rgb / kPi * sun_E.rgb * cos_i;
#ifdef ROADLUX_SKY_AMBIENT
  L += m0.rgb / kPi * sky_E.rgb * 0.5 * (1.0 + n.z);
#endif
  if (m0.a > 0.0 && cos_i > 0.0) {
    vec3 h = normalize(v + sun_dir.xyz);
    L += sun_E.rgb * cos_i * m0.a * (shininess + 8.0) / (8.0 * kPi) * pow(max(dot(n, h), 0.0), shininess);
  }
  return L;
}

// The same for a material slot of the Phong block.
vec3 phong_luminance(int material, vec3 n, vec3 v) {
  return phong_shade(phong_materials[2 * material], phong_materials[2 * material + 1].x, n, v);
}

#ifdef ROADLUX_HEADLAMPS
// The lamps of `lamps` (bit i: lamp i; every_lamp() or tile_lamps()) on a Phong surface at the
// eye-relative point p: the same BRDF under E_perp cos(theta_i). A loop over the set bits, so
// that llvmpipe leaves it when every lane's mask is spent (a tile's lanes share one). The lamp
// index is the first active lane's (readFirstInvocationARB), uniform across the subgroup: with
// an index per lane llvmpipe fetches each lamp's Lamps block lane by lane, which cost what the
// tile lists saved (docs/benchmarks.md). Lanes whose mask lacks that lamp skip it; where the
// lanes' masks differ (a GPU's wave across tiles) the loop runs their union.
vec3 phong_lamps(vec4 m0, float shininess, vec3 n, vec3 v, vec3 p, uint lamps) {
  vec3 L = vec3(0.0);
  while (lamps != 0u) {
#ifdef GL_ARB_shader_ballot
    int i = findLSB(readFirstInvocationARB(lamps));
#else
    int i = findLSB(lamps);
#endif
    if ((lamps & (1u << uint(i))) == 0u) continue;
    lamps &= ~(1u << uint(i));
    vec3 l;
    float E = lamp_E_perp(i, p, l);
    float cos_i = dot(n, l);
    if (cos_i <= 0.0 || E <= 0.0) continue;
    vec3 f = m0.rgb / kPi;
    if (m0.a > 0.0) f += vec3(m0.a * (shininess + 8.0) / (8.0 * kPi) * pow(max(dot(n, normalize(v + l)), 0.0), shininess));
    L += f * (E * cos_i);
  }
  return L;
}
#endif
