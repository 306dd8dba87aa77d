// Disability glare (GLARE variant): the CIE 146:2002 general disability glare equation,
// L_veil / E = f(theta) = 10/theta^3 + (5/theta^2 + 0.1 p/theta) A + 0.0025 p (theta in degrees,
// 0.1..100 deg, A = 1 + (age/62.5)^4, p the eye pigmentation), split in two parts that add up to
// it exactly:
//   far:  f_far(theta) = f(theta) beyond theta_0; inside it the quadratic in theta^2 that meets
//         f with its slope at theta_0 (C1, smooth across the source), drawn at reduced
//         resolution and added bilinearly upsampled (glare.frag, GlarePass);
//   near: f(theta) - f_far(theta) inside theta_0, 0 beyond, drawn at full resolution over one
//         rectangle a source (glare_near.frag).
// Bilinear interpolation of f_far at spacing h errs by about (h^2 / 8)(f'' + f'/theta), which
// for the steepest term 10/theta^3 is 1.9 (h / theta)^2 of f: GlarePass sets theta_0 = 20 h,
// 0.5 % at theta_0 and less beyond (measured in the GL test GlareVeilSplitFollowsCie146).
float veil_f(float theta) {
  float A = glare_params.y, p = glare_params.z;
  return 10.0 / (theta * theta * theta) + (5.0 / (theta * theta) + 0.1 * p / theta) * A + 0.0025 * p;
}

// d f / d theta.
float veil_df(float theta) {
  float A = glare_params.y, p = glare_params.z;
  return -30.0 / (theta * theta * theta * theta) - (10.0 / (theta * theta * theta) + 0.1 * p / (theta * theta)) * A;
}

// The angle (deg) between the unit vectors a and b, by 2 asin(|a - b| / 2): exact in float
// down to the 0.1 deg the equation starts at.
float veil_angle(vec3 a, vec3 b) { return 2.0 * asin(min(0.5 * length(a - b), 1.0)) * kDegPerRad; }

float veil_far(float theta) {
  float t0 = glare_params.w;
  if (theta >= t0) return theta <= 100.0 ? veil_f(theta) : 0.0;
  return veil_f(t0) + veil_df(t0) * (theta * theta - t0 * t0) / (2.0 * t0);
}

float veil_near(float theta) {
  float t0 = glare_params.w;
  if (theta >= t0) return 0.0;
  return veil_f(max(theta, 0.1)) - (veil_f(t0) + veil_df(t0) * (theta * theta - t0 * t0) / (2.0 * t0));
}
