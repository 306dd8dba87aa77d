#pragma once
// Measured BTFs: import of a Bonn UBO2003 image set, and rectification of photographs into
// texture space with a homography (normalised DLT), which is how a user's own measurements enter.

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec2.hpp>

#include "roadlux/support/error.hpp"

namespace roadlux::btf {

struct ImportOptions {
  std::string dir;          // the image set
  std::string out;          // .btf
  double scale = 1.0;       // linear pixel value -> B (sr^-1): the set's absolute calibration
  bool half = true;
  size_t max_strip_bytes = 512u << 20;  // memory for one strip of texel rows of all images
  std::function<void(double done, double total)> progress;
};

struct ImportResult {
  int width = 0, height = 0;
  size_t images = 0;
  std::vector<std::string> missing;     // expected names not found
  std::vector<std::string> unreadable;  // found but not decodable
};

// File names "tl015 pl000 tv060 pv000.jpg" and the older "tl015_pl000_tv060_pv000.jpg" /
// "tl015pl000tv060pv000.png"; JPEG, PNG, TIFF, BMP or EXR; sRGB-encoded formats are decoded to
// linear. Streams in strips of texel rows: memory stays under max_strip_bytes.
// `result` lists what was found, missing and unreadable, also when the import fails.
Result<void> import_ubo2003(const ImportOptions& options, ImportResult* result);

// Parses a UBO2003 name into (theta_l, phi_l, theta_v, phi_v) degrees.
std::optional<std::array<int, 4>> parse_ubo_name(const std::string& file_name);
std::string ubo_name(int tl, int pl, int tv, int pv);  // the canonical spelling, .jpg

// Row-major 3x3 homography with dst ~ H src.
using Homography = std::array<double, 9>;
// Normalised DLT (Hartley): both point sets moved to their centroid and scaled to mean
// distance sqrt 2, the 2n x 9 system solved by SVD, the result denormalised. 4 or more
// correspondences, not all collinear.
Result<Homography> homography_dlt(const std::vector<glm::dvec2>& src, const std::vector<glm::dvec2>& dst);
glm::dvec2 apply_homography(const Homography& h, const glm::dvec2& p);

// Resamples a photograph into a width x height texture: texture point t is read from the image
// at H^-1 t, bilinearly, in linear light. Pixel coordinates: (0, 0) is the top-left corner of
// the top-left pixel.
Result<void> rectify_image(const std::string& in, const std::string& out, const std::vector<glm::dvec2>& image_points,
                           const std::vector<glm::dvec2>& texture_points, int width, int height);

}  // namespace roadlux::btf
