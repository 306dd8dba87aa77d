// Headlamps (HEADLAMPS variant): the intensity of each lamp from its photometry's float
// tables, with the grids and the float bilinear of headlamps/lamp_table.hpp (the cell's four
// nodes in one texelFetch, no fixed-point filtering weights, which on GPUs carry 8 bits), so
// the CPU twin predicts every value; the illuminance
// perpendicular to the ray E_perp = I / d^2, and in fog the extinction exp(-beta d) of the
// lamp's leg (the eye's leg is apply_fog's).
#ifdef ROADLUX_HEADLAMPS
// One RGBA32F layer per photometry holds both grids: the core in rows [0, core rows), the
// periphery below it, each texel the four float nodes of the cell it starts (LampLights packs
// them), so a lookup is one fetch with no branch between the grids (llvmpipe executes both
// sides of a divergent branch).
layout(binding = 4) uniform sampler2DArray lamp_tables;  // cd
// The lamps' tile lists (lamp_tiles.hpp): per tile of ROADLUX_LAMP_TILE_PX pixels, bit i set
// where lamp i may give a road or ground point of the tile more than the threshold luminance.
layout(binding = 3) uniform usampler2D lamp_tiles;

// Every lamp in use, as a mask.
uint every_lamp() {
  int count = int(lamp_count.x + 0.5);
  return count >= 32 ? 0xffffffffu : (1u << uint(count)) - 1u;
}
// The lamps this fragment's tile evaluates (the road and the ground only: their surfaces are
// what the lists bound).
uint tile_lamps() { return texelFetch(lamp_tiles, ivec2(gl_FragCoord.xy) / ROADLUX_LAMP_TILE_PX, 0).r; }

// cd towards the unit direction d in the lamp frame (x forward, y left, z up); Type A angles.
float lamp_intensity(vec3 d, int layer) {
  if (d.x < 0.0) return 0.0;  // nothing behind the lamp
  // V = atan2(z, x) taken as atan(z / x), x >= 0 here: no quadrant logic, 3 % of a night
  // road pass on llvmpipe (x = 0 gives +-90 deg, or 0 when z = 0 too).
  vec2 a = vec2(asin(clamp(-d.y, -1.0, 1.0)), atan(d.z / max(d.x, 1e-30))) * kDegPerRad;
  const vec2 core_lo = vec2(ROADLUX_LAMP_CORE_H0, ROADLUX_LAMP_CORE_V0), core_hi = vec2(ROADLUX_LAMP_CORE_H1, ROADLUX_LAMP_CORE_V1);
  const vec2 peri_lo = vec2(ROADLUX_LAMP_PERIPHERY_H0, ROADLUX_LAMP_PERIPHERY_V0);
  bool core = all(greaterThanEqual(a, core_lo)) && all(lessThanEqual(a, core_hi));
  vec2 x = core ? (a - core_lo) * ROADLUX_LAMP_CORE_INV_STEP : (a - peri_lo) * ROADLUX_LAMP_PERIPHERY_INV_STEP;
  ivec2 nodes = core ? ROADLUX_LAMP_CORE_NODES : ROADLUX_LAMP_PERIPHERY_NODES;
  int row0 = core ? 0 : ROADLUX_LAMP_CORE_NODES.y;
  x = clamp(x, vec2(0.0), vec2(nodes - 1));
  ivec2 i = min(ivec2(x), nodes - 2);
  vec2 f = x - vec2(i);
  i.y += row0;
  vec4 t = texelFetch(lamp_tables, ivec3(i, layer), 0);  // the cell's nodes (h, v), (h + 1, v), (h, v + 1), (h + 1, v + 1)
  float bottom = t.x + (t.y - t.x) * f.x;
  float top = t.z + (t.w - t.z) * f.x;
  return bottom + (top - bottom) * f.y;
}

// Lamp i at the eye-relative point p: E_perp (lx, with the lamp leg's extinction) and the unit
// vector l from p towards the lamp. Closer than 1 mm reads as 1 mm, as the CPU model.
float lamp_E_perp(int i, vec3 p, out vec3 l) {
  vec4 a = lamp_data[4 * i];
  vec3 to_lamp = a.xyz - p;
  float d2 = dot(to_lamp, to_lamp);
  if (d2 < 1e-12) {
    l = vec3(0.0, 0.0, 1.0);
    return 0.0;
  }
  float d = sqrt(d2);
  l = to_lamp / d;
  vec3 out_dir = vec3(-dot(lamp_data[4 * i + 1].xyz, l), -dot(lamp_data[4 * i + 2].xyz, l), -dot(lamp_data[4 * i + 3].xyz, l));
  float E = lamp_intensity(out_dir, int(lamp_data[4 * i + 1].w + 0.5)) * a.w / max(d2, 1e-6);
#ifdef ROADLUX_FOG
  E *= exp(-fog.x * d);
#endif
  return E;
}
#endif
