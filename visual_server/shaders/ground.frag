// The ground plane beyond the road, below the horizon (clipped in fullscreen.vert) where the
// road left the depth buffer empty: the infinite plane at the eye height below the eye, shaded
// with the Phong ground material at the ray's analytic hit point (for the lamps and the fog).
in vec2 v_ndc;
in vec3 v_ray;
in vec3 v_origin;
layout(location = 0) out vec4 out_luminance;  // cd/m2

void main() {
  vec3 dir = normalize(v_ray);
  vec3 p = v_origin + v_ray * ((-eye.x - v_origin.z) / min(v_ray.z, -1e-30));
  const vec3 n = vec3(0.0, 0.0, 1.0);
  vec3 L = phong_luminance(ROADLUX_GROUND_MATERIAL, n, -dir);
#ifdef ROADLUX_HEADLAMPS
  L += phong_lamps(phong_materials[2 * ROADLUX_GROUND_MATERIAL], phong_materials[2 * ROADLUX_GROUND_MATERIAL + 1].x, n, -dir, p,
                    tile_lamps());
#endif
  out_luminance = vec4(apply_fog(L, length(p), dir), 1.0);
}
