layout(location = 0) in vec3 in_position;  // m, relative to the tile's origin
layout(location = 1) in vec3 in_normal;
layout(location = 2) in float in_material;

out vec3 v_eye_position;  // world position minus the eye, m
out vec3 v_normal;
flat out int v_material;

void main() {
  // eye_from_tile was formed in double on the CPU: only small numbers reach the GPU, so a
  // vertex 1e6 m from the world origin is as precise as one next to it.
  v_eye_position = in_position + eye_from_tile.xyz;
  v_normal = in_normal;
  v_material = int(in_material + 0.5);
  gl_Position = clip_from_eye * vec4(v_eye_position, 1.0);
}
