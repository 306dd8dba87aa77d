// The factored PCA road's angular factors (btf.glsl BTF_FACTORED): the road's triangles of one
// material drawn at 1/scale of the frame's resolution, each fragment writing one source's Gamma
// for one component group into 3 consecutive layers of an RGBA32F array (layer 3 (groups s +
// g) + channel). One program for the sun and sky, one for a lamp (btf_factor_lamp.glsl): llvmpipe
// runs both sides of a branch under a mask, so a branch on the source would cost every fragment
// both. The depth it leaves says which texels the road covered.
in vec3 v_eye_position;
in vec2 v_uv;
in vec2 v_tangent;
flat in ivec3 v_sun_index[2];
flat in vec3 v_sun_weight[2];

layout(binding = 9) uniform sampler2DArray btf0_basis;  // the factored layout (btf.glsl)
layout(binding = 10) uniform sampler2D btf0_pcasky;
layout(binding = 12) uniform usampler2DArray btf0_lookup;

// x: the lamp (lamp programs); y: the group g.
layout(location = 0) uniform ivec4 factor_batch;

layout(location = 0) out vec4 out_factor[3];

// G[channel] += sum over the sample pairs of w_a w_b E basis(layer 3 g + channel).
void factor_pairs(BtfDirs L, BtfDirs V, int g, vec3 E, inout vec4 G[3]) {
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      vec3 w = (L.weight[a] * V.weight[b]) * E;
      for (int ch = 0; ch < 3; ++ch) G[ch] += w[ch] * texelFetch(btf0_basis, ivec3(V.index[b], L.index[a], 3 * g + ch), 0);
    }
}

void main() {
  vec3 v = towards_viewer(v_eye_position);
  vec2 tc = normalize(v_tangent);
  mat3 to_surface = transpose(mat3(vec3(tc, 0.0), vec3(-tc.y, tc.x, 0.0), vec3(0.0, 0.0, 1.0)));
  BtfDirs V = btf_weights(btf0_lookup, 0, 1, to_surface * v);
  int g = factor_batch.y;
  vec4 G[3] = vec4[3](vec4(0.0), vec4(0.0), vec4(0.0));
#ifdef ROADLUX_FACTOR_LAMP
  vec3 wi = to_surface * normalize(lamp_data[4 * factor_batch.x].xyz - v_eye_position);
  factor_pairs(btf_weights(btf0_lookup, 0, 0, wi), V, g, wi.z > 0.0 ? vec3(1.0) : vec3(0.0), G);
#else
  vec3 sun = (to_surface * sun_dir.xyz).z > 0.0 ? sun_E.rgb : vec3(0.0);
  factor_pairs(BtfDirs(v_sun_index[0], v_sun_weight[0]), V, g, sun, G);
#ifdef ROADLUX_SKY_AMBIENT
  for (int b = 0; b < 3; ++b) {
    vec3 w = V.weight[b] * sky_E.rgb;
    for (int ch = 0; ch < 3; ++ch) G[ch] += w[ch] * texelFetch(btf0_pcasky, ivec2(V.index[b], 3 * g + ch), 0);
  }
#endif
#endif
  for (int ch = 0; ch < 3; ++ch) out_factor[ch] = G[ch];
}
