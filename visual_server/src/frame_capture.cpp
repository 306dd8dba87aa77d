#include "frame_capture.hpp"

#include "roadlux/visual_server/image_io.hpp"

namespace roadlux::visual_server {

Result<std::string> encode_frame(Renderer& renderer, v1::ImageFormat format) {
  if (format == v1::IMAGE_FORMAT_EXR) return encode_exr_rgb(renderer.read_linear_rgb(), renderer.width(), renderer.height());
  if (format == v1::IMAGE_FORMAT_NONE) return std::string();
  return encode_png_rgba8(renderer.read_display_rgba8(), renderer.width(), renderer.height());
}

}  // namespace roadlux::visual_server
