// One triangle that covers the screen; v_ndc in [-1, 1]. v_ray: the eye-relative point on the
// near plane under the pixel (ENU, m), an affine function of v_ndc, so interpolating it from
// the corners is exact and the fragment only normalises it.
out vec2 v_ndc;
out vec3 v_ray;
void main() {
  vec2 p = vec2((gl_VertexID == 1) ? 3.0 : -1.0, (gl_VertexID == 2) ? 3.0 : -1.0);
  v_ndc = p;
  vec4 q = eyedir_from_clip * vec4(p, 1.0, 1.0);
  v_ray = q.xyz / q.w;
  gl_Position = vec4(p, 0.0, 1.0);
}
