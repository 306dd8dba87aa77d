// After the variant #defines and the uniform blocks (uniform_blocks.def), before every shader.
const float kPi = 3.14159265358979;
const float kDegPerRad = 57.295779513082321;

// Sky luminance for a direction (ENU, unit): the clear-sky illuminance spread over the
// hemisphere with a horizon brightening g(mu) = 1 + 2 exp(-8 mu), normalised so that the sky
// produces exactly sky_E on a horizontal plane: integral of L cos(theta) dOmega = sky_E.
// Normalisation N = 2 * integral_0^1 g(mu) mu dmu = 1 + (1 - 9 e^-8) / 16.
// sky_shape: the luminance per unit sky_E at elevation sine mu.
float sky_shape(float mu) {
  const float N = 1.0 + (1.0 - 9.0 * exp(-8.0)) / 16.0;
  return (1.0 + 2.0 * exp(-8.0 * max(mu, 0.0))) / (kPi * N);
}
vec3 sky_luminance(vec3 dir) { return sky_E.rgb * sky_shape(dir.z); }

// The unit vector from a surface point (eye-relative position p) towards the viewer: towards the
// eye's position, or under a parallel projection (eye.z = 1) along the view axis, the same for
// every pixel.
vec3 towards_viewer(vec3 p) {
  if (eye.z > 0.5) return normalize((eyedir_from_clip * vec4(0.0, 0.0, 1.0, 0.0)).xyz);
  return -p / max(length(p), 1e-6);
}
