layout(location = 0) in vec3 in_position;  // m, relative to the tile's origin
layout(location = 1) in vec3 in_normal;
layout(location = 2) in float in_material;
layout(location = 3) in vec2 in_surface;   // m: arc length from the tile's start, lateral offset
layout(location = 4) in vec2 in_tangent;   // cos, sin of the road's heading

out vec3 v_eye_position;  // world position minus the eye, m
out vec2 v_uv;            // BTF tiles: integer part the tile, fraction the place in it
out vec2 v_tangent;
flat out ivec3 v_sun_index[2];
flat out vec3 v_sun_weight[2];

// The candidate maps of both sets (what is not bound reads as zeros and is not used).
layout(binding = 12) uniform usampler2DArray btf0_lookup;
layout(binding = 19) uniform usampler2DArray btf1_lookup;

void main() {
  v_eye_position = in_position + eye_from_tile.xyz;
  // The tile's start in BTF tiles came from the CPU in double (tile_phase): only the arc length
  // within the mesh tile (< 100 m) is multiplied here, so uv keeps its digits anywhere on the road.
  float phase = tile_phase[clamp(int(btf_tile.z + 0.5), 0, 3)];
  v_uv = vec2(in_surface.x * btf_tile.x + phase, in_surface.y * btf_tile.y);
  v_tangent = in_tangent;
  // The sun's interpolation weights: its direction in the surface frame is the same all over a
  // straight road, so they are formed here, once a vertex, not once a pixel (45 ms a 1280x1024
  // frame on llvmpipe).
  // (Vertex shaders are compiled without variant bits: PHONG_TEXTURED computes these too and
  // does not read them.)
  vec2 tc = normalize(in_tangent);
  vec3 wi = vec3(dot(sun_dir.xy, tc), dot(sun_dir.xy, vec2(-tc.y, tc.x)), sun_dir.z);
  BtfDirs s0 = btf_weights(btf0_lookup, 0, 0, wi), s1 = btf_weights(btf1_lookup, 1, 0, wi);
  v_sun_index[0] = s0.index, v_sun_weight[0] = s0.weight;
  v_sun_index[1] = s1.index, v_sun_weight[1] = s1.weight;
  gl_Position = clip_from_eye * vec4(v_eye_position, 1.0);
}
