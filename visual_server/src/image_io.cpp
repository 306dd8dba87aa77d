#include "roadlux/visual_server/image_io.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <fmt/format.h>
#include <unistd.h>

namespace roadlux::visual_server {
namespace {

Result<std::string> encode(const char* name, const OIIO::ImageSpec& spec, const void* pixels) {
  std::vector<unsigned char> buffer;
  OIIO::Filesystem::IOVecOutput vecout(buffer);
  auto out = OIIO::ImageOutput::create(name, &vecout);
  if (!out) return make_error(fmt::format("OpenImageIO has no writer for {}: {}", name, OIIO::geterror()));
  if (!out->supports("ioproxy")) return make_error(fmt::format("the OpenImageIO {} writer cannot write to memory", name));
  if (!out->open(name, spec) || !out->write_image(spec.format, pixels) || !out->close())
    return make_error(fmt::format("encoding {} failed: {}", name, out->geterror()));
  return std::string(buffer.begin(), buffer.end());
}

}  // namespace

Result<std::string> encode_png_rgba8(const std::vector<uint8_t>& rgba, int width, int height) {
  OIIO::ImageSpec spec(width, height, 4, OIIO::TypeDesc::UINT8);
  spec.attribute("oiio:ColorSpace", "sRGB");
  return encode("frame.png", spec, rgba.data());
}

Result<std::string> encode_exr_rgb(const std::vector<float>& rgb, int width, int height) {
  OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::FLOAT);
  spec.attribute("oiio:ColorSpace", "Linear");
  spec.attribute("compression", "zip");
  spec.attribute("roadlux:units", "cd/m2 per linear Rec.709 channel");
  // No wall-clock time in the file (OpenImageIO would add one): the same frame gives the same
  // bytes, so that replays can be compared file by file.
  spec.attribute("DateTime", "");
  return encode("frame.exr", spec, rgb.data());
}

Result<LinearImage> read_image_linear(const std::string& path) {
  OIIO::ImageBuf buf(path);
  if (!buf.read(0, 0, true, OIIO::TypeDesc::FLOAT)) return make_error(fmt::format("{}: cannot read image: {}", path, buf.geterror()));
  const auto& spec = buf.spec();
  const std::string cs = spec.get_string_attribute("oiio:ColorSpace", "");
  OIIO::ImageBuf lin = buf;
  if (cs == "sRGB" || (cs.empty() && spec.format == OIIO::TypeDesc::UINT8)) {
    lin = OIIO::ImageBufAlgo::colorconvert(buf, "sRGB", "linear");
  }
  LinearImage img;
  img.width = spec.width;
  img.height = spec.height;
  img.rgb.resize(static_cast<size_t>(img.width) * img.height * 3);
  const int nch = std::min(spec.nchannels, 3);
  OIIO::ROI roi(0, img.width, 0, img.height, 0, 1, 0, nch);
  std::vector<float> tmp(static_cast<size_t>(img.width) * img.height * nch);
  lin.get_pixels(roi, OIIO::TypeDesc::FLOAT, tmp.data());
  for (size_t i = 0; i < static_cast<size_t>(img.width) * img.height; ++i)
    for (int c = 0; c < 3; ++c) img.rgb[i * 3 + c] = tmp[i * nch + std::min(c, nch - 1)];
  return img;
}

}  // namespace roadlux::visual_server
