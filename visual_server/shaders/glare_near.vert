// One rectangle a glare source (instanced): the NDC rectangle [3i+2] that holds its cone
// theta < theta_0 (GlarePass computes it), with the pixel's ray as fullscreen.vert forms it.
out vec3 v_ray;
flat out int v_source;
void main() {
  vec4 r = glare_sources[3 * gl_InstanceID + 2];
  vec2 p = vec2((gl_VertexID & 1) != 0 ? r.z : r.x, (gl_VertexID & 2) != 0 ? r.w : r.y);
  vec4 q = eyedir_from_clip * vec4(p, 1.0, 1.0);
  v_ray = q.xyz / q.w;
  v_source = gl_InstanceID;
  gl_Position = vec4(p, 0.0, 1.0);
}
