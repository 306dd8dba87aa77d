// The BTF road material (BTF variants): cmf decoded with btf::Decoder's arithmetic
// (btf/src/btfc.cpp CmfDecoder), between the sampled directions with the weights of
// btf::DirectionInterpolator (their candidates from a parabolic map: btf_surface.hpp), lit by the
// sun (B E_perp), the sky (one integral per light cluster, made on the CPU each frame), the
// headlamps (B I / d^2) and, on the wet BTF, the water layer's analytic reflection.
//
// Two texture sets: 0 the dry BTF (units 8..16), 1 the wet one (units 17..27, with its water
// layer). BTF alone draws set 0; BTF_WET set 1; BTF_WET + BTF_BLEND both, mixed by the wet
// weight. Every table is an integer or float texture read with texelFetch: no filtering, so the
// shader sees the bytes the CPU decoder multiplies.
#if defined(ROADLUX_BTF) && (!defined(ROADLUX_BTF_WET) || defined(ROADLUX_BTF_BLEND))
#define ROADLUX_BTF_DRY 1
#endif

// Sampled directions: the 3 with non-zero weight and their weights.
struct BtfDirs {
  ivec3 index;
  vec3 weight;
};

float btf_angle(vec3 a, vec3 b) { return atan(length(cross(a, b)), dot(a, b)); }

// The weights of the samples near the unit direction d (surface frame, z >= 0), as
// candidate_weights in btf_surface.cpp. lookup: RGBA16UI, 8 candidates a cell in two layers,
// layers 0-1 lights, 2-3 views; dirs: RGBA32F, the sample directions, row 0 lights, row 1 views.
BtfDirs btf_weights(usampler2DArray lookup, sampler2D dirs, int row, vec3 d) {
  d.z = max(d.z, 0.0);
  d = normalize(d);
  vec2 p = d.xy / (1.0 + d.z);
  ivec2 cell = clamp(ivec2(floor((p * 0.5 + 0.5) * float(ROADLUX_BTF_LOOKUP_SIDE))), ivec2(0), ivec2(ROADLUX_BTF_LOOKUP_SIDE - 1));
  ivec4 c0 = ivec4(texelFetch(lookup, ivec3(cell, 2 * row), 0)), c1 = ivec4(texelFetch(lookup, ivec3(cell, 2 * row + 1), 0));
  // The 4 nearest of the 8 candidates, nearest first.
  vec4 a = vec4(1e30);
  ivec4 id = ivec4(c0.x);
  int prev = -1;
  for (int k = 0; k < 8; ++k) {
    int c = k < 4 ? c0[k] : c1[k - 4];
    if (c == prev) continue;  // a repeat pads a short sampling
    prev = c;
    float x = btf_angle(texelFetch(dirs, ivec2(c, row), 0).xyz, d);
    if (x >= a.w) continue;
    if (x < a.z) {
      a.w = a.z, id.w = id.z;
      if (x < a.y) {
        a.z = a.y, id.z = id.y;
        if (x < a.x) {
          a.y = a.x, id.y = id.x;
          a.x = x, id.x = c;
        } else {
          a.y = x, id.y = c;
        }
      } else {
        a.z = x, id.z = c;
      }
    } else {
      a.w = x, id.w = c;
    }
  }
  BtfDirs r;
  if (a.x < 1e-6 || !(a.w < 1e29) || a.w <= a.x) {
    r.index = ivec3(id.x);
    r.weight = vec3(1.0, 0.0, 0.0);
    return r;
  }
  vec3 raw = max(vec3(1.0) / a.xyz - vec3(1.0 / a.w), vec3(0.0));
  r.index = id.xyz;
  r.weight = raw / (raw.x + raw.y + raw.z);
  return r;
}

// One set's tables. index: RGBA16UI per texel (H, U, V cluster, 16-bit log scale); hmaps: RGBA8UI,
// row = H cluster, column = GSHD cell; uv: RGBA8UI, rows [0, ku) the U clusters over the light
// samples, rows [ku, ku + kv) the V clusters over the view samples; scales: R32F, row 0 H, 1 U, 2 V
// per cluster; hcell: R16UI, the GSHD cell of (light row, view column).
struct BtfTexel {
  uvec4 id;
  float k;  // s h_scale u_scale v_scale / 255^3 (0: a black texel)
};

BtfTexel btf_texel(usampler2D index, sampler2D scales, int set, ivec2 texel) {
  BtfTexel t;
  t.id = texelFetch(index, texel, 0);
  if (t.id.a == 0u) {
    t.k = 0.0;
    return t;
  }
  vec2 range = btf_scale[set].xy;
  float s = exp(range.x + float(t.id.a - 1u) / 65534.0 * (range.y - range.x));
  t.k = s * texelFetch(scales, ivec2(int(t.id.x), 0), 0).r * texelFetch(scales, ivec2(int(t.id.y), 1), 0).r *
        texelFetch(scales, ivec2(int(t.id.z), 2), 0).r / (255.0 * 255.0 * 255.0);
  return t;
}

// B(x, wi, wo) in 1/sr between the samples: sum over the light and view weights of the decoded
// sample pairs, each s H(cell of the pair) U(light) V(view).
vec3 btf_decode(usampler2D hmaps, usampler2D uv, usampler2D hcell, int set, BtfTexel t, BtfDirs L, BtfDirs V) {
  if (t.k == 0.0) return vec3(0.0);
  int ku = int(btf_dims[set].w + 0.5);
  vec3 Vf[3];
  for (int b = 0; b < 3; ++b) Vf[b] = V.weight[b] > 0.0 ? vec3(texelFetch(uv, ivec2(V.index[b], ku + int(t.id.z)), 0).rgb) : vec3(0.0);
  vec3 acc = vec3(0.0);
  for (int a = 0; a < 3; ++a) {
    if (L.weight[a] <= 0.0) continue;
    vec3 U = vec3(texelFetch(uv, ivec2(L.index[a], int(t.id.y)), 0).rgb);
    for (int b = 0; b < 3; ++b) {
      if (V.weight[b] <= 0.0) continue;
      int cell = int(texelFetch(hcell, ivec2(V.index[b], L.index[a]), 0).r);
      vec3 H = vec3(texelFetch(hmaps, ivec2(cell, int(t.id.x)), 0).rgb);
      acc += (L.weight[a] * V.weight[b]) * (H * U * Vf[b]);
    }
  }
  return t.k * acc;
}

// The sky (btf_surface.hpp): s sum_b w_b Hbar_j(view b) V(view b) S_k, per unit sky illuminance.
// sky: RGBA32F, row 0 S_k per U cluster; skyh: RGBA32F, Hbar_j(v) at (v, j).
vec3 btf_sky(usampler2D uv, sampler2D sky, sampler2D skyh, int set, BtfTexel t, BtfDirs V) {
  if (t.k == 0.0) return vec3(0.0);
  int ku = int(btf_dims[set].w + 0.5);
  vec3 acc = vec3(0.0);
  for (int b = 0; b < 3; ++b) {
    if (V.weight[b] <= 0.0) continue;
    vec3 H = texelFetch(skyh, ivec2(V.index[b], int(t.id.x)), 0).rgb;
    acc += V.weight[b] * H * vec3(texelFetch(uv, ivec2(V.index[b], ku + int(t.id.z)), 0).rgb);
  }
  return t.k * acc * texelFetch(sky, ivec2(int(t.id.y), 0), 0).rgb * sky_E.rgb;
}

// The water layer (wet set): W(x, wo) between the view samples, each clamp(mean + sum_r c_r b_r, 0, 1)
// as CompressedWater::visibility. coef: RGBA8UI per texel (rank <= 4); basis: R32F, row 0 the
// mean, row 1 + r component r, over the view samples.
float btf_water_visibility(usampler2D coef, sampler2D basis, ivec2 texel, BtfDirs V) {
  int rank = int(btf_water.x + 0.5);
  uvec4 code = texelFetch(coef, texel, 0);
  vec4 c;
  for (int r = 0; r < 4; ++r) c[r] = btf_water_range[r].x + btf_water_range[r].y * float(code[r]);
  float W = 0.0;
  for (int b = 0; b < 3; ++b) {
    if (V.weight[b] <= 0.0) continue;
    float w = texelFetch(basis, ivec2(V.index[b], 0), 0).r;
    for (int r = 0; r < rank; ++r) w += c[r] * texelFetch(basis, ivec2(V.index[b], 1 + r), 0).r;
    W += V.weight[b] * clamp(w, 0.0, 1.0);
  }
  return W;
}

// Unpolarised Fresnel reflectance of a dielectric of relative index eta (btf::fresnel_dielectric).
float water_fresnel(float cos_i, float eta) {
  cos_i = clamp(cos_i, 0.0, 1.0);
  float sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
  if (sin_t2 >= 1.0) return 1.0;
  float cos_t = sqrt(1.0 - sin_t2);
  float rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  float rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

// btf::water_lobe_closed_form: B_water in 1/sr for a source of angular radius delta (rad), GGX
// at alpha_e^2 = alpha^2 + delta^2 / (4 cos theta_o) with height-correlated Smith. 1 - cos^2 is
// formed as x^2 + y^2, so the peak's denominator keeps its digits in float where alpha_e ~ 0.005.
float water_lobe(vec3 wi, vec3 wo, float alpha, float delta, float ior) {
  if (wi.z <= 0.0 || wo.z <= 0.0) return 0.0;
  float a2 = alpha * alpha + delta * delta / (4.0 * wo.z);
  if (a2 < 1e-8) return 0.0;  // a mirror under a point: a Dirac
  vec3 h = normalize(wi + wo);
  float s2h = dot(h.xy, h.xy), c2h = h.z * h.z;
  float den = a2 * c2h + s2h;
  float D = a2 / (kPi * den * den);
  float li = 0.5 * (-1.0 + sqrt(1.0 + a2 * dot(wi.xy, wi.xy) / max(wi.z * wi.z, 1e-12)));
  float lo = 0.5 * (-1.0 + sqrt(1.0 + a2 * dot(wo.xy, wo.xy) / max(wo.z * wo.z, 1e-12)));
  return water_fresnel(dot(wi, h), ior) * D / ((1.0 + li + lo) * 4.0 * wo.z);
}
