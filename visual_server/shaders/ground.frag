// The ground plane under the eye beyond the road, below the horizon (clipped in
// fullscreen.vert) where the road left the depth buffer empty: the infinite plane, shaded with
// the Phong ground material at its analytic distance (eye height over -dir.z) for the fog.
in vec2 v_ndc;
in vec3 v_ray;
layout(location = 0) out vec4 out_luminance;  // cd/m2

void main() {
  vec3 dir = normalize(v_ray);
  vec3 L = phong_luminance(ROADLUX_GROUND_MATERIAL, vec3(0.0, 0.0, 1.0), -dir);
  out_luminance = vec4(apply_fog(L, eye.x / max(-dir.z, 1e-9)), 1.0);
}
