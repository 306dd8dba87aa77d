#pragma once
// One photometric model behind IES LM-63 and EULUMDAT: intensity in cd for any direction in the
// lamp frame, bilinearly interpolated on the file's own angular grid (kept as stored, with its
// symmetry applied at lookup, so that grid points come back exactly).
//
// Lamp frame: x along the photometric axis (forward), y left, z up. Angles of each type:
//   Type A (automotive; polar axis = lamp y): V = atan2(z, x) is the elevation of the plane
//     turned about y, H = asin(-y) the lateral angle in that plane; H > 0 right, V > 0 up.
//   Type B (polar axis = lamp z): H = atan2(-y, x) azimuth, V = asin(z) elevation; H > 0 right.
//   Type C (polar axis = lamp z, angles from nadir): C = atan2(y, x) counter-clockwise from x
//     seen from above, gamma = acos(-z) from straight down.

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

namespace roadlux::headlamps {

enum class PhotometricType { kA = 3, kB = 2, kC = 1 };  // the IES codes: 1 = C, 2 = B, 3 = A
enum class FileFormat { kIes, kEulumdat, kGenerated };

// What the horizontal angles encode (IES: first and last horizontal angle; LDT: Isym).
enum class HorizontalSymmetry {
  kNone,        // full range stored
  kRotational,  // one plane (C) stands for all
  kBilateral,   // C: 0-180 stored, mirror about the C0-C180 plane; A/B: 0..90 stored, I(-H) = I(H)
  kBilateral90, // C: 90-270 stored, mirror about the C90-C270 plane
  kQuadrant,    // C: 0-90 stored, mirrored about both planes
};

struct Photometry {
  FileFormat format = FileFormat::kIes;
  std::string format_version;    // "LM-63-2002", "EULUMDAT", ...
  std::string source;            // file name, for messages
  PhotometricType type = PhotometricType::kC;
  HorizontalSymmetry symmetry = HorizontalSymmetry::kNone;
  bool vertical_mirror = false;  // A/B with vertical angles 0..90: I(-V) = I(V)
  std::vector<double> vertical_deg;    // increasing
  std::vector<double> horizontal_deg;  // increasing
  std::vector<double> candela;         // [h * vertical.size() + v], cd, every factor applied
  // The file's own numbers.
  int num_lamps = 1;
  double lumens_per_lamp = -1;  // -1: absolute photometry
  double multiplier = 1;
  double input_watts = 0;
  std::vector<std::pair<std::string, std::string>> keywords;  // IES [KEY] value, LDT header lines
  std::string tilt = "NONE";

  size_t nv() const { return vertical_deg.size(); }
  size_t nh() const { return horizontal_deg.size(); }
  double at(size_t h, size_t v) const { return candela[h * vertical_deg.size() + v]; }

  // Intensity in the file's own angles (degrees): for A/B (H, V), for C (C, gamma).
  double intensity_at_angles(double horizontal_deg, double vertical_deg) const;
  // Intensity towards a direction in the lamp frame (need not be unit length).
  double intensity(const glm::dvec3& direction_lamp) const;

  // The file's lumens (num_lamps * lumens_per_lamp), or nullopt for absolute photometry.
  std::optional<double> file_lumens() const;
};

// Angles of a lamp-frame direction in the given type's convention, degrees: (horizontal, vertical).
std::pair<double, double> angles_from_direction(PhotometricType type, const glm::dvec3& d);
// Unit lamp-frame direction from the type's angles.
glm::dvec3 direction_from_angles(PhotometricType type, double horizontal_deg, double vertical_deg);

struct PhotometrySummary {
  double flux_lm = 0;                 // integral of I over the sphere
  double max_cd = 0;
  double max_horizontal_deg = 0, max_vertical_deg = 0;  // file's angles of the maximum
  glm::dvec3 max_direction{1, 0, 0};  // lamp frame
  // Beam spread through the maximum, degrees: full widths where I falls to 50 % and 10 % of max,
  // along the horizontal and the vertical angle of the file's convention.
  double spread50_horizontal_deg = 0, spread50_vertical_deg = 0;
  double spread10_horizontal_deg = 0, spread10_vertical_deg = 0;
};

PhotometrySummary summarize(const Photometry& p);

// Luminous flux, lm: the integral of the interpolated intensity over the solid angle, by
// 3x3 Gauss-Legendre on every cell of the grid (with the symmetry's mirror images).
double luminous_flux_lm(const Photometry& p);

// A sampled intensity table for the renderer: Type A angles over [-h, h] x [-v, v] degrees,
// width x height nodes (corner-aligned), float cd, row-major from V = -v (bottom) up.
struct IntensityTexture {
  int width = 0, height = 0;
  double half_h_deg = 0, half_v_deg = 0;
  std::vector<float> cd;
  double lookup(double h_deg, double v_deg) const;  // bilinear, 0 outside
};
IntensityTexture sample_intensity_texture(const Photometry& p, int width, int height, double half_h_deg,
                                          double half_v_deg);

struct TextureError {
  double max_abs_cd = 0;          // over random directions inside the texture
  double rms_cd = 0;
  double max_relative_above_1pct = 0;  // |error| / I where I > 1 % of the maximum
  int samples = 0;
};
TextureError texture_error(const Photometry& p, const IntensityTexture& t, int samples, unsigned seed = 1);

}  // namespace roadlux::headlamps
