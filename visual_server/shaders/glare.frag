// The far part of the disability glare veil of every visible source (glare.glsl), at reduced
// resolution into an R32F target that GlarePass adds to the HDR colour upsampled. Occluded
// sources have E = 0 in GlareVisible (glare_visibility.frag, drawn just before).
in vec2 v_ndc;
in vec3 v_ray;
layout(std430, binding = 0) readonly buffer GlareVisible { float glare_visible_E[]; };
layout(location = 0) out vec4 out_veil;  // cd/m2

void main() {
  vec3 dir = normalize(v_ray);
  float L = 0.0;
  int n = int(glare_params.x + 0.5);
  for (int i = 0; i < n; ++i) L += glare_visible_E[i] * veil_far(veil_angle(dir, glare_sources[3 * i].xyz));
  out_veil = vec4(L, 0.0, 0.0, 0.0);
}
