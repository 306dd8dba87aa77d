// One triangle that covers the screen; v_ndc in [-1, 1]. The pixel's ray, eye-relative (ENU,
// m): from v_origin along v_ray. Perspective: the origin is the eye and v_ray the point on the
// near plane; parallel (eye.z = 1): the origin is that point and v_ray runs to the far plane.
// Both are affine in v_ndc, so interpolating them from the corners is exact and the fragment
// only normalises the ray.
// With ROADLUX_CLIP_SIDE defined (+1 above the horizon, -1 below), the triangle is clipped at
// the horizon (where the ray's z changes sign, also affine in v_ndc): the sky and the ground
// each shade only their own pixels, with no branch between them.
// With ROADLUX_NDC_REMAP defined (ndc_remap.glsl), the viewport's NDC p stands for the frame's
// p * ndc_remap.xy + ndc_remap.zw: a reduced-resolution target with a margin (GlarePass).
#ifdef ROADLUX_NDC_REMAP
layout(location = 0) uniform vec4 ndc_remap;
#endif
out vec2 v_ndc;
out vec3 v_ray;
out vec3 v_origin;
void main() {
  vec2 vp = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
#ifdef ROADLUX_NDC_REMAP
  vec2 p = vp * ndc_remap.xy + ndc_remap.zw;
#else
  vec2 p = vp;
#endif
  v_ndc = p;
  vec4 q = eyedir_from_clip * vec4(p, 1.0, 1.0);
  if (eye.z > 0.5) {
    vec4 f = eyedir_from_clip * vec4(p, 0.0, 1.0);
    v_origin = q.xyz / q.w;
    v_ray = f.xyz / f.w - v_origin;
  } else {
    v_origin = vec3(0.0);
    v_ray = q.xyz / q.w;
  }
#ifdef ROADLUX_CLIP_SIDE
  gl_ClipDistance[0] = ROADLUX_CLIP_SIDE * v_ray.z;
#endif
  gl_Position = vec4(vp, 0.0, 1.0);
}
