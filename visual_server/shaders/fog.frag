// Koschmieder fog over everything drawn: L' = L T + L_fog (1 - T), T = exp(-beta d), applied by
// blending (src = L_fog (1 - T), alpha = T; dst' = src + dst * alpha) so the HDR target is read
// and written once. d comes from the depth buffer; where it is empty, from the fog layer for
// the sky and from the ground plane under the eye.
in vec2 v_ndc;
in vec3 v_ray;
layout(location = 0) out vec4 out_fog;

layout(binding = 0) uniform sampler2D u_depth;  // reversed-Z: 0 = infinitely far

void main() {
  float depth = texelFetch(u_depth, ivec2(gl_FragCoord.xy), 0).r;
  float d;
  if (depth > 0.0) {
    vec4 p = eyedir_from_clip * vec4(v_ndc, depth, 1.0);
    d = length(p.xyz / p.w);
  } else {
    vec3 dir = normalize(v_ray);
    d = dir.z >= 0.0 ? fog.y / max(dir.z, 1e-3) : eye.x / max(-dir.z, 1e-9);
  }
  float T = exp(-fog.x * d);
  out_fog = vec4(fog_L.rgb * (1.0 - T), T);
}
