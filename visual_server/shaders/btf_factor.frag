// The factored PCA road's angular factors (btf.glsl BTF_FACTORED): the cover of the factored
// materials drawn at 1/scale of the frame's resolution, each fragment writing one source's Gamma
// for one component group into 3 consecutive layers of an RGBA32F array (layer base + 3 (groups
// s + g) + channel), and with btf_factor_pair.glsl a second set's into 3 more. One program for
// the sun and sky, one for a lamp (btf_factor_lamp.glsl): llvmpipe runs both sides of a branch
// under a mask, so a branch on the source would cost every fragment both.
in vec3 v_eye_position;
in vec2 v_uv;
in vec2 v_tangent;
flat in ivec3 v_sun_index[2];
flat in vec3 v_sun_weight[2];

// The set's basis in the factored layout (btf.glsl), sky table and candidate maps: the dry
// set's units, or the wet set's (ROADLUX_FACTOR_SET 1: BtfMaterial::bind).
#if ROADLUX_FACTOR_SET == 1
layout(binding = 16) uniform sampler2DArray btf_factor_basis;
layout(binding = 17) uniform sampler2D btf_factor_pcasky;
layout(binding = 19) uniform usampler2DArray btf_factor_lookup;
#else
layout(binding = 9) uniform sampler2DArray btf_factor_basis;
layout(binding = 10) uniform sampler2D btf_factor_pcasky;
layout(binding = 12) uniform usampler2DArray btf_factor_lookup;
#endif
#ifdef ROADLUX_FACTOR_PAIR
// A second set of the same directions and group count (btf_factor_pair.glsl), into layers 3-5
// of the batch: one batch's vertices and interpolation weights serve both.
layout(binding = 28) uniform sampler2DArray btf_pair_basis;
layout(binding = 29) uniform sampler2D btf_pair_pcasky;
const int kSets = 2;
#else
const int kSets = 1;
#endif

// x: the lamp (lamp programs); y: the group g.
layout(location = 0) uniform ivec4 factor_batch;

layout(location = 0) out vec4 out_factor[3 * kSets];
#if ROADLUX_FACTOR_SET == 1 && !defined(ROADLUX_FACTOR_LAMP)
// The wet set's water layer between the view samples, unclamped (BTF_WET_FACTORED): two more
// layers after the batch's, w0 = (M, B_1, B_2, B_3) and w1 = (B_4, 0, 0, 0), where M and B_r
// are the mean and components interpolated at this texel's view, so that a pixel's W is
// clamp(M + sum_r c_r B_r, 0, 1) for its texel's codes c_r. (The sky's mirror image, F(theta_o)
// L_sky(theta_o), stays per pixel: near grazing the Fresnel factor changes by 10-20 % over a
// texel of this pass at 1/8, and taken here it drew bands across the wet road.)
layout(binding = 23) uniform sampler2D btf1_water_basis;
layout(location = 3 * kSets) out vec4 out_water[2];
#endif

// G[channel] += sum over the sample pairs of w_a w_b E basis(layer 3 g + channel).
void factor_pairs(sampler2DArray basis, BtfDirs L, BtfDirs V, int g, vec3 E, inout vec4 G[3]) {
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      vec3 w = (L.weight[a] * V.weight[b]) * E;
      for (int ch = 0; ch < 3; ++ch) G[ch] += w[ch] * texelFetch(basis, ivec3(V.index[b], L.index[a], 3 * g + ch), 0);
    }
}

// One set's Gamma for this batch's source (light weights L, illuminance E) and group g.
void factors(sampler2DArray basis, sampler2D pcasky, BtfDirs L, BtfDirs V, vec3 E, int g, out vec4 G[3]) {
  G = vec4[3](vec4(0.0), vec4(0.0), vec4(0.0));
  factor_pairs(basis, L, V, g, E, G);
#if !defined(ROADLUX_FACTOR_LAMP) && defined(ROADLUX_SKY_AMBIENT)
  for (int b = 0; b < 3; ++b) {
    vec3 w = V.weight[b] * sky_E.rgb;
    for (int ch = 0; ch < 3; ++ch) G[ch] += w[ch] * texelFetch(pcasky, ivec2(V.index[b], 3 * g + ch), 0);
  }
#endif
}

void main() {
  vec3 v = towards_viewer(v_eye_position);
  vec2 tc = normalize(v_tangent);
  mat3 to_surface = transpose(mat3(vec3(tc, 0.0), vec3(-tc.y, tc.x, 0.0), vec3(0.0, 0.0, 1.0)));
  BtfDirs V = btf_weights(btf_factor_lookup, ROADLUX_FACTOR_SET, 1, to_surface * v);
  int g = factor_batch.y;
#ifdef ROADLUX_FACTOR_LAMP
  vec3 wi = to_surface * normalize(lamp_data[4 * factor_batch.x].xyz - v_eye_position);
  BtfDirs L = btf_weights(btf_factor_lookup, ROADLUX_FACTOR_SET, 0, wi);
  vec3 E = wi.z > 0.0 ? vec3(1.0) : vec3(0.0);
#else
  BtfDirs L = BtfDirs(v_sun_index[ROADLUX_FACTOR_SET], v_sun_weight[ROADLUX_FACTOR_SET]);
  vec3 E = (to_surface * sun_dir.xyz).z > 0.0 ? sun_E.rgb : vec3(0.0);
#endif
  vec4 G[3];
  factors(btf_factor_basis, btf_factor_pcasky, L, V, E, g, G);
  for (int ch = 0; ch < 3; ++ch) out_factor[ch] = G[ch];
#ifdef ROADLUX_FACTOR_PAIR
  factors(btf_pair_basis, btf_pair_pcasky, L, V, E, g, G);
  for (int ch = 0; ch < 3; ++ch) out_factor[3 + ch] = G[ch];
#endif
#if ROADLUX_FACTOR_SET == 1 && !defined(ROADLUX_FACTOR_LAMP)
  // Rows past the layer's rank are not read (rank 0: the mean alone; without a layer, rank -1
  // and a stand-in row of zeros, never used: btf_water.x = 0).
  int rank = int(btf_water.x + 0.5) - 1;
  vec4 m0 = vec4(0.0), m1 = vec4(0.0);
  for (int b = 0; b < 3; ++b) {
    int at = V.index[b];
    float w = V.weight[b];
    m0.x += w * texelFetch(btf1_water_basis, ivec2(at, 0), 0).r;
    if (rank >= 1) m0.y += w * texelFetch(btf1_water_basis, ivec2(at, 1), 0).r;
    if (rank >= 2) m0.z += w * texelFetch(btf1_water_basis, ivec2(at, 2), 0).r;
    if (rank >= 3) m0.w += w * texelFetch(btf1_water_basis, ivec2(at, 3), 0).r;
    if (rank >= 4) m1.x += w * texelFetch(btf1_water_basis, ivec2(at, 4), 0).r;
  }
  out_water[0] = m0;
  out_water[1] = m1;
#endif
}
