in vec3 v_eye_position;
flat in vec3 v_normal;
flat in vec4 v_phong0;
flat in float v_shininess;

layout(location = 0) out vec4 out_luminance;  // cd/m2 per linear Rec.709 channel

void main() {
  float d = length(v_eye_position);
  vec3 v = towards_viewer(v_eye_position);
  vec3 n = normalize(v_normal);
  vec3 L = phong_shade(v_phong0, v_shininess, n, v);
#ifdef ROADLUX_HEADLAMPS
  L += phong_lamps(v_phong0, v_shininess, n, v, v_eye_position, eye_from_tile.w > 0.5 ? every_lamp() : tile_lamps());
#endif
  out_luminance = vec4(apply_fog(L, d, -v), 1.0);
}
