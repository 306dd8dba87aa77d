#pragma once
// Headlamp airlight in fog: light of a point lamp scattered once towards the eye along a view
// ray (Sun, Ramamoorthi, Narasimhan & Nayar 2005, "A practical analytic single scattering
// model for real time rendering"), in the form the shaders evaluate, and the reference it is
// checked against.
//
// An isotropic source of intensity I0 (cd) at distance D from the eye, a view ray at angle
// gamma from the direction to the source, ending at distance D_vp (a surface; infinity for the
// sky), homogeneous fog of extinction beta = scattering (albedo 1), isotropic phase 1/(4 pi):
//   L = integral_0^D_vp beta I0 exp(-beta (x + d(x))) / (4 pi d(x)^2) dx,  d(x)^2 = D^2 + x^2 - 2 x D cos(gamma).
// With h = D sin(gamma), t = x - D cos(gamma) = h tan(theta) and xi = pi/4 + theta/2, since
// x + d = D cos(gamma) + h tan(xi) and dx / d^2 = 2 dxi / h:
//   L = A0 [F(A1, xi_vp) - F(A1, gamma/2)],  A0 = beta^2 I0 exp(-T cos(gamma)) / (2 pi T sin(gamma)),
//   A1 = T sin(gamma),  T = beta D,  xi_vp = pi/4 + atan((D_vp - D cos(gamma)) / h) / 2 (pi/2 at infinity),
//   F(u, v) = integral_0^v exp(-u tan(xi)) dxi.
// F is tabulated (R32F) over s = u / (1 + u) in [0, 1] and v in [0, pi/2], as G = (1 + u) F,
// which stays between 0 and pi/2 and tends to 1 - exp(-u tan v)... as u grows.

#include <vector>

namespace roadlux::visual_server {

// F(u, v) by composite Gauss-Legendre quadrature (reference; 1e-12 relative).
double airlight_f(double u, double v);

struct AirlightTable {
  int ns = 0, nv = 0;       // nodes over s = u / (1 + u) in [0, 1] and v in [0, pi/2], corner-aligned
  std::vector<float> g;     // [j * ns + i]: (1 + u) F(u, v)
  // Bilinear in (s, v) in float, as the shader's texture filtering does it.
  double f(double u, double v) const;
};
AirlightTable make_airlight_table(int ns, int nv);

// The analytic model above; `table` null evaluates F exactly.
double point_airlight(double beta_per_m, double intensity_cd, double lamp_distance_m, double gamma_rad, double ray_length_m,
                      const AirlightTable* table = nullptr);
// The single-scattering integral itself, by quadrature along the ray in n panels (the
// reference the analytic model is tested against).
double point_airlight_quadrature(double beta_per_m, double intensity_cd, double lamp_distance_m, double gamma_rad,
                                 double ray_length_m, int panels = 4000);

// The table size the renderer uses (chosen by `roadlux bench fog`).
inline constexpr int kAirlightTableS = 256, kAirlightTableV = 128;

}  // namespace roadlux::visual_server
