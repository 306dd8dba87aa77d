#pragma once
// A rendered frame as file bytes: PNG tone-mapped for display, EXR in cd/m2 for measurement.

#include <string>

#include "roadlux/support/error.hpp"
#include "roadlux/v1/control.pb.h"
#include "roadlux/visual_server/renderer.hpp"

namespace roadlux::visual_server {

// Empty bytes for IMAGE_FORMAT_NONE (metadata only).
Result<std::string> encode_frame(Renderer& renderer, v1::ImageFormat format);

}  // namespace roadlux::visual_server
