#ifndef ROADLUX_FACTOR_OUTLINE
layout(location = 0) in vec3 in_position;  // m, relative to the tile's origin
layout(location = 1) in vec3 in_normal;
layout(location = 2) in float in_material;
layout(location = 3) in vec2 in_surface;   // m: arc length from the tile's start, lateral offset
layout(location = 4) in vec2 in_tangent;   // cos, sin of the road's heading
#endif

out vec3 v_eye_position;  // world position minus the eye, m
out vec2 v_uv;            // BTF tiles: integer part the tile, fraction the place in it
out vec2 v_tangent;
flat out ivec3 v_sun_index[2];
flat out vec3 v_sun_weight[2];

// The candidate maps of both sets (what is not bound reads as zeros and is not used).
layout(binding = 12) uniform usampler2DArray btf0_lookup;
layout(binding = 19) uniform usampler2DArray btf1_lookup;

// The outputs for one road vertex (position relative to the tile's origin, m; arc length and
// lateral offset, m; heading's cos and sin), without gl_Position.
void emit(vec3 position, vec2 surface, vec2 tangent) {
  v_eye_position = position + eye_from_tile.xyz;
  // The tile's start in BTF tiles came from the CPU in double (tile_phase): only the arc length
  // within the mesh tile (< 100 m) is multiplied here, so uv keeps its digits anywhere on the road.
  float phase = tile_phase[clamp(int(btf_tile.z + 0.5), 0, 3)];
  v_uv = vec2(surface.x * btf_tile.x + phase, surface.y * btf_tile.y);
  v_tangent = tangent;
  // The sun's interpolation weights: its direction in the surface frame is the same all over a
  // straight road, so they are formed here, once a vertex, not once a pixel (45 ms a 1280x1024
  // frame on llvmpipe). Only for a set that the fragment shader decodes under the sun: the dry
  // set decoded per pixel or in the sun's factors (btf_factor_sun.glsl), the wet set decoded
  // per pixel or in its sun's factors. The factored road's own draw, a lamp's factors and
  // PHONG_TEXTURED read none: a weight is 2 ms of the factors' pass at 1/4 of 1280x1024, where
  // vertices cost as much as texels.
  vec2 tc = normalize(tangent);
  vec3 wi = vec3(dot(sun_dir.xy, tc), dot(sun_dir.xy, vec2(-tc.y, tc.x)), sun_dir.z);
  v_sun_index[0] = v_sun_index[1] = ivec3(0);
  v_sun_weight[0] = v_sun_weight[1] = vec3(0.0);
#if defined(ROADLUX_BTF_DRY_DECODED) || (defined(ROADLUX_BTF_DRY) && defined(ROADLUX_FACTOR_SUN))
  BtfDirs s0 = btf_weights(btf0_lookup, 0, 0, wi);
  v_sun_index[0] = s0.index, v_sun_weight[0] = s0.weight;
#endif
#if (defined(ROADLUX_BTF_WET_DECODED) && !defined(ROADLUX_FACTOR_SUN) && !defined(ROADLUX_FACTOR_LAMP)) || \
    (defined(ROADLUX_FACTOR_SUN) && ROADLUX_FACTOR_SET == 1)
  BtfDirs s1 = btf_weights(btf1_lookup, 1, 0, wi);
  v_sun_index[1] = s1.index, v_sun_weight[1] = s1.weight;
#endif
}

#ifndef ROADLUX_FACTOR_OUTLINE
void main() {
  emit(in_position, in_surface, in_tangent);
  gl_Position = clip_from_eye * vec4(v_eye_position, 1.0);
}
#else
// BTF_FACTORED's outline band (btf_factor_outline.glsl, RoadPass::draw_factors): each outline
// edge of a material's triangles as a quad (4 vertices, 2 indexed triangles) that reaches kReach
// texels of the factors' target beyond the edge on either side and beyond its ends, with the
// ends' own outputs (so constant across the band, linear along it). The vertices are pulled
// from the road's vertex buffer: scenarios::RoadVertex as 11 floats (position 0, surface 7,
// tangent 9; road_pass.cpp asserts the layout).
layout(std430, binding = 1) readonly buffer RoadVertices { float road_vertices[]; };
layout(std430, binding = 2) readonly buffer OutlineEdges { uint outline_edges[]; };  // 2 vertex indices an edge
layout(location = 1) uniform vec2 outline_target;  // the factors' target, texels

const float kReach = 0.75;

struct Raw {
  vec3 position;
  vec2 surface, tangent;
};
Raw road_vertex(uint i) {
  uint b = 11u * i;
  return Raw(vec3(road_vertices[b], road_vertices[b + 1u], road_vertices[b + 2u]), vec2(road_vertices[b + 7u], road_vertices[b + 8u]),
             vec2(road_vertices[b + 9u], road_vertices[b + 10u]));
}
Raw mix_raw(Raw a, Raw b, float t) { return Raw(mix(a.position, b.position, t), mix(a.surface, b.surface, t), mix(a.tangent, b.tangent, t)); }

void main() {
  int edge = gl_VertexID / 4, corner = gl_VertexID % 4;
  uint ia = outline_edges[2 * edge], ib = outline_edges[2 * edge + 1];
  Raw a = road_vertex(ia), b = road_vertex(ib);
  vec4 ca = clip_from_eye * vec4(a.position + eye_from_tile.xyz, 1.0), cb = clip_from_eye * vec4(b.position + eye_from_tile.xyz, 1.0);
  // An end behind the eye moves along the edge to w = kMinW (clip coordinates and the outputs
  // are affine along it); the GPU clips the rest at the near plane. Both behind: nothing.
  const float kMinW = 1e-3;
  if (ca.w < kMinW && cb.w < kMinW) {
    emit(a.position, a.surface, a.tangent);
    gl_Position = vec4(0.0, 0.0, 2.0, 1.0);  // beyond the near plane
    return;
  }
  if (ca.w < kMinW) {
    float t = (kMinW - ca.w) / (cb.w - ca.w);
    a = mix_raw(a, b, t);
    ca = mix(ca, cb, t);
  } else if (cb.w < kMinW) {
    float t = (kMinW - cb.w) / (ca.w - cb.w);
    b = mix_raw(b, a, t);
    cb = mix(cb, ca, t);
  }
  vec2 pa = (ca.xy / ca.w) * 0.5 * outline_target, pb = (cb.xy / cb.w) * 0.5 * outline_target;  // texels from the centre
  vec2 d = pb - pa;
  float len = length(d);
  vec2 t = len > 1e-6 ? d / len : vec2(1.0, 0.0), n = vec2(-t.y, t.x);
  // Corners (a, -), (a, +), (b, +), (b, -); the triangles 0 1 2 and 0 2 3.
  bool at_b = corner >= 2;
  float side = (corner == 1 || corner == 2) ? 1.0 : -1.0;
  vec2 offset = kReach * (side * n + (at_b ? t : -t));  // texels
  Raw r = at_b ? b : a;
  vec4 c = at_b ? cb : ca;
  emit(r.position, r.surface, r.tangent);
  c.xy += 2.0 * offset / outline_target * c.w;
  gl_Position = c;
}
#endif
