#include "frame_capture.hpp"

#include "roadlux/visual_server/image_io.hpp"

namespace roadlux::visual_server {

Result<std::string> encode_frame(Renderer& renderer, v1::ImageFormat format) {
  std::string err;
  std::optional<std::string> bytes = std::string();
  if (format == v1::IMAGE_FORMAT_EXR)
    bytes = encode_exr_rgb(renderer.read_linear_rgb(), renderer.width(), renderer.height(), &err);
  else if (format != v1::IMAGE_FORMAT_NONE)
    bytes = encode_png_rgba8(renderer.read_display_rgba8(), renderer.width(), renderer.height(), &err);
  if (!bytes) return make_error(err);
  return std::move(*bytes);
}

}  // namespace roadlux::visual_server
