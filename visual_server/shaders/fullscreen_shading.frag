// Reference for benchmarks: one full-screen pass of the Phong road material (asphalt, with
// its specular lobe), every pixel shaded once, the cost a frame is compared with.
in vec2 v_ndc;
in vec3 v_ray;
layout(location = 0) out vec4 out_luminance;
void main() {
  vec3 dir = normalize(v_ray);
  out_luminance = vec4(phong_luminance(ROADLUX_ASPHALT_MATERIAL, vec3(0.0, 0.0, 1.0), -dir), 1.0);
}
