layout(location = 0) in vec3 in_position;  // m, relative to the tile's origin
layout(location = 1) in vec3 in_normal;
layout(location = 2) in float in_material;
layout(location = 3) in vec2 in_surface;   // m: arc length from the tile's start, lateral offset
layout(location = 4) in vec2 in_tangent;   // cos, sin of the road's heading

out vec3 v_eye_position;  // world position minus the eye, m
out vec2 v_uv;            // BTF tiles: integer part the tile, fraction the place in it
out vec2 v_tangent;

void main() {
  v_eye_position = in_position + eye_from_tile.xyz;
  // The tile's start in BTF tiles came from the CPU in double (tile_phase): only the arc length
  // within the mesh tile (< 100 m) is multiplied here, so uv keeps its digits anywhere on the road.
  float phase = tile_phase[clamp(int(btf_tile.z + 0.5), 0, 3)];
  v_uv = vec2(in_surface.x * btf_tile.x + phase, in_surface.y * btf_tile.y);
  v_tangent = in_tangent;
  gl_Position = clip_from_eye * vec4(v_eye_position, 1.0);
}
