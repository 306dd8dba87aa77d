#pragma once
// Image files through OpenImageIO: PNG for display, EXR for measurement (cd/m2 kept).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "roadlux/support/error.hpp"

namespace roadlux::visual_server {

struct LinearImage {
  int width = 0, height = 0;
  std::vector<float> rgb;  // top row first, cd/m2
};

// Encoded file bytes.
Result<std::string> encode_png_rgba8(const std::vector<uint8_t>& rgba, int width, int height);
Result<std::string> encode_exr_rgb(const std::vector<float>& rgb, int width, int height);

// Reads any image OpenImageIO knows as linear float RGB (PNG/JPEG are sRGB-decoded).
Result<LinearImage> read_image_linear(const std::string& path);

}  // namespace roadlux::visual_server
