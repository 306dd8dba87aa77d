// Per-frame data shared by every pass (std140, binding 0). Units: lx for illuminance,
// cd/m2 for luminance, metres for distances. Mirrors FrameUniforms in renderer.cpp.
layout(std140, binding = 0) uniform Frame {
  mat4 clip_from_world;     // camera-relative: world positions minus eye_world
  mat4 eyedir_from_clip;    // inverse of the rotation-only clip_from_world, for sky rays
  vec4 eye_world;           // xyz: eye position, m
  vec4 sun_dir;             // xyz: unit vector towards the sun (ENU)
  vec4 sun_E;               // rgb: illuminance perpendicular to the sun, lx
  vec4 sky_E;               // rgb: diffuse sky illuminance on a horizontal plane, lx
  vec4 fog;                 // x: extinction beta = 2.996 / V, 1/m; y: fog layer depth, m
  vec4 fog_L;               // rgb: airlight (fog) luminance, cd/m2
  vec4 view;                // x: angular size of a pixel, rad
  vec4 materials[10];       // per material: [2i] albedo rgb + specular, [2i+1].x shininess
};

const float kPi = 3.14159265358979;

// Sky luminance for a direction (ENU, unit): the clear-sky illuminance spread over the
// hemisphere with a horizon brightening g(mu) = 1 + 2 exp(-8 mu), normalised so that the sky
// produces exactly sky_E on a horizontal plane: integral of L cos(theta) dOmega = sky_E.
// Normalisation N = 2 * integral_0^1 g(mu) mu dmu = 1 + (1 - 9 e^-8) / 16.
vec3 sky_luminance(vec3 dir) {
  const float N = 1.0 + (1.0 - 9.0 * exp(-8.0)) / 16.0;
  float mu = max(dir.z, 0.0);
  return sky_E.rgb * (1.0 + 2.0 * exp(-8.0 * mu)) / (kPi * N);
}

// Koschmieder: the apparent luminance after d metres of fog of extinction beta.
vec3 apply_fog(vec3 L, float d) {
#ifdef ROADLUX_FOG
  float T = exp(-fog.x * d);
  return L * T + fog_L.rgb * (1.0 - T);
#else
  return L;
#endif
}
