layout(location = 0) in vec3 in_position;  // world, m
layout(location = 1) in vec3 in_normal;
layout(location = 2) in float in_material;

uniform vec3 u_offset;  // m, added to the position (the ground plane follows the eye)

out vec3 v_rel_position;  // world position relative to the eye, m
out vec3 v_normal;
flat out int v_material;

void main() {
  // Camera-relative: subtract the eye in double on the CPU side (eye_world, u_offset) so
  // that float positions keep millimetre precision far from the world origin.
  v_rel_position = in_position + u_offset - eye_world.xyz;
  v_normal = in_normal;
  v_material = int(in_material + 0.5);
  gl_Position = clip_from_world * vec4(v_rel_position, 1.0);
}
