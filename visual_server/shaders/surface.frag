in vec3 v_eye_position;
in vec3 v_normal;
flat in int v_material;

layout(location = 0) out vec4 out_luminance;  // cd/m2 per linear Rec.709 channel

void main() {
  vec3 v = -v_eye_position / max(length(v_eye_position), 1e-6);
  out_luminance = vec4(phong_luminance(v_material, normalize(v_normal), v), 1.0);
}
