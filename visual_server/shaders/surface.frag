in vec3 v_rel_position;
in vec3 v_normal;
flat in int v_material;

layout(location = 0) out vec4 out_luminance;  // cd/m2 per linear Rec.709 channel

// The baseline shading the BTF work is measured against: Lambert plus normalised Blinn-Phong.
// L = rho/pi * (E_sun cos(theta_i) + E_sky (1 + n_z)/2) + k_s (s + 8)/(8 pi) (n.h)^s E_sun cos(theta_i)
void main() {
  vec3 n = normalize(v_normal);
  vec4 m0 = materials[2 * v_material];
  float shininess = materials[2 * v_material + 1].x;
  vec3 albedo = m0.rgb;
  float cos_i = max(dot(n, sun_dir.xyz), 0.0);
  vec3 L = albedo / kPi * sun_E.rgb * cos_i;
#ifdef ROADLUX_SKY_AMBIENT
  L += albedo / kPi * sky_E.rgb * 0.5 * (1.0 + n.z);
#endif
  float d = length(v_rel_position);
  vec3 v = -v_rel_position / max(d, 1e-6);
  if (m0.a > 0.0 && cos_i > 0.0) {
    vec3 h = normalize(v + sun_dir.xyz);
    L += sun_E.rgb * cos_i * m0.a * (shininess + 8.0) / (8.0 * kPi) * pow(max(dot(n, h), 0.0), shininess);
  }
  out_luminance = vec4(apply_fog(L, d), 1.0);
}
