layout(location = 0) in vec3 in_position;  // m, relative to the tile's origin
layout(location = 1) in vec3 in_normal;
layout(location = 2) in float in_material;

out vec3 v_eye_position;  // world position minus the eye, m
flat out vec3 v_normal;   // per triangle: the road is planar triangle by triangle
// The material's parameters, fetched once per vertex rather than indexed per fragment.
flat out vec4 v_phong0;    // albedo rgb + specular reflectance
flat out float v_shininess;

void main() {
  // eye_from_tile was formed in double on the CPU: only small numbers reach the GPU, so a
  // vertex 1e6 m from the world origin is as precise as one next to it.
  v_eye_position = in_position + eye_from_tile.xyz;
  v_normal = in_normal;
  int m = int(in_material + 0.5);
  v_phong0 = phong_materials[2 * m];
  v_shininess = phong_materials[2 * m + 1].x;
  gl_Position = clip_from_eye * vec4(v_eye_position, 1.0);
}
