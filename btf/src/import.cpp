#include "roadlux/support/read_file.hpp"
#include "roadlux/btf/import.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>

#include <Eigen/Dense>
#include <glm/geometric.hpp>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/sampling.hpp"
#include "roadlux/support/atomic_file.hpp"

namespace roadlux::btf {
namespace {

namespace fs = std::filesystem;

float srgb_to_linear(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

bool is_srgb_format(const std::string& ext) {
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".tif" || ext == ".tiff";
}

}  // namespace

std::optional<std::array<int, 4>> parse_ubo_name(const std::string& name) {
  static const std::regex re(R"(^tl(\d{1,3})[ _-]?pl(\d{1,3})[ _-]?tv(\d{1,3})[ _-]?pv(\d{1,3})\.(jpe?g|png|bmp|tiff?|exr)$)",
                             std::regex::icase);
  std::smatch m;
  if (!std::regex_match(name, m, re)) return std::nullopt;
  return std::array<int, 4>{std::stoi(m[1]), std::stoi(m[2]), std::stoi(m[3]), std::stoi(m[4])};
}

std::string ubo_name(int tl, int pl, int tv, int pv) { return fmt::format("tl{:03} pl{:03} tv{:03} pv{:03}.jpg", tl, pl, tv, pv); }

static bool import_into(const ImportOptions& o, ImportResult* res, std::string* error) {
  std::error_code ec;
  if (!fs::is_directory(o.dir, ec)) {
    *error = o.dir + ": not a directory";
    return false;
  }
  const auto dirs = ubo2003_directions();
  std::map<std::array<int, 4>, fs::path> files;
  for (const auto& entry : fs::directory_iterator(o.dir)) {
    if (!entry.is_regular_file()) continue;
    if (auto key = parse_ubo_name(entry.path().filename().string())) files[*key] = entry.path();
  }
  auto key_of = [](const Direction& l, const Direction& v) {
    return std::array<int, 4>{static_cast<int>(std::lround(l.theta_deg)), static_cast<int>(std::lround(l.phi_deg)),
                              static_cast<int>(std::lround(v.theta_deg)), static_cast<int>(std::lround(v.phi_deg))};
  };
  std::vector<fs::path> paths;  // [light * 81 + view]
  for (const auto& l : dirs)
    for (const auto& v : dirs) {
      const auto k = key_of(l, v);
      auto it = files.find(k);
      if (it == files.end()) {
        res->missing.push_back(ubo_name(k[0], k[1], k[2], k[3]));
        paths.emplace_back();
      } else {
        paths.push_back(it->second);
      }
    }
  if (!res->missing.empty()) {
    std::string list;
    for (size_t i = 0; i < std::min<size_t>(10, res->missing.size()); ++i) list += "\n  " + res->missing[i];
    *error = fmt::format("{}: {} of the {} UBO2003 images are missing:{}{}", o.dir, res->missing.size(), paths.size(), list,
                         res->missing.size() > 10 ? fmt::format("\n  ... and {} more", res->missing.size() - 10) : "");
    return false;
  }
  // Regular files only: a FIFO among the images would block OpenImageIO's open.
  for (const auto& p : paths)
    if (auto regular = support::regular_file_size(p.string(), "image"); !regular) {
      *error = regular.message();
      return false;
    }
  // Size from the first image; every image must match.
  auto first = OIIO::ImageInput::open(paths[0].string());
  if (!first) {
    *error = fmt::format("{}: cannot read: {}", paths[0].string(), OIIO::geterror());
    return false;
  }
  const int W = first->spec().width, H = first->spec().height;
  first->close();
  res->width = W;
  res->height = H;
  BtfHeader h;
  h.width = W;
  h.height = H;
  h.lights = h.views = dirs;
  h.sampling_name = "ubo2003";
  h.value_type = o.half ? ValueType::kHalf : ValueType::kFloat;
  h.provenance_json = fmt::format(R"({{"tool": "roadlux btf import", "source": "{}", "scale": {}}})", fs::absolute(o.dir).string(), o.scale);
  auto created = BtfWriter::create(o.out, h);
  if (!created) {
    *error = created.message();
    return false;
  }
  auto& w = *created;
  const size_t nimg = paths.size(), per_texel = h.values_per_texel();
  const size_t row_bytes = static_cast<size_t>(W) * per_texel * sizeof(float);
  const int strip = std::clamp(static_cast<int>(o.max_strip_bytes / std::max<size_t>(row_bytes, 1)), 1, H);
  std::vector<float> buf, line(static_cast<size_t>(W) * 4);
  // Texel row y is image row H - 1 - y (texture y up): strips go from the image's bottom up.
  for (int y0 = 0; y0 < H; y0 += strip) {
    const int rows = std::min(strip, H - y0);
    buf.assign(static_cast<size_t>(rows) * W * per_texel, 0.0f);
    for (size_t k = 0; k < nimg; ++k) {
      const size_t light = k / dirs.size(), view = k % dirs.size();
      auto in = OIIO::ImageInput::open(paths[k].string());
      if (!in || in->spec().width != W || in->spec().height != H) {
        res->unreadable.push_back(paths[k].filename().string());
        *error = in ? fmt::format("{}: is {}x{}, the set's first image is {}x{}", paths[k].string(), in->spec().width,
                                  in->spec().height, W, H)
                    : fmt::format("{}: cannot read: {}", paths[k].string(), OIIO::geterror());
        return false;
      }
      std::string ext = paths[k].extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      const bool srgb = is_srgb_format(ext);
      const int nch = in->spec().nchannels;
      line.resize(static_cast<size_t>(W) * nch);
      // Image rows in increasing order: JPEG and PNG decode sequentially, and reading upwards
      // would make the decoder start over for every row.
      for (int img_row = H - y0 - rows; img_row <= H - 1 - y0; ++img_row) {
        const int r = H - 1 - y0 - img_row;
        if (!in->read_scanline(img_row, 0, OIIO::TypeDesc::FLOAT, line.data())) {
          res->unreadable.push_back(paths[k].filename().string());
          *error = fmt::format("{}: row {} cannot be decoded: {}", paths[k].string(), img_row, in->geterror());
          return false;
        }
        for (int x = 0; x < W; ++x)
          for (int c = 0; c < 3; ++c) {
            float v = line[static_cast<size_t>(x) * nch + std::min(c, nch - 1)];
            if (srgb) v = srgb_to_linear(v);
            buf[(static_cast<size_t>(r) * W + x) * per_texel + h.index(light, view, c)] = static_cast<float>(v * o.scale);
          }
      }
      in->close();
      if (o.progress) o.progress(static_cast<double>(y0) * nimg + static_cast<double>(k + 1) * rows, static_cast<double>(H) * nimg);
    }
    if (auto wr = w->write_texels(buf.data(), static_cast<size_t>(rows) * W); !wr) {
      *error = wr.message();
      return false;
    }
  }
  res->images = nimg;
  if (auto fin = w->finish(); !fin) {
    *error = fin.message();
    return false;
  }
  return true;
}

static std::optional<Homography> dlt(const std::vector<glm::dvec2>& src, const std::vector<glm::dvec2>& dst,
                                     std::string* error) {
  if (src.size() != dst.size() || src.size() < 4) {
    *error = fmt::format("a homography needs 4 or more point pairs, got {} and {}", src.size(), dst.size());
    return std::nullopt;
  }
  // Hartley normalisation.
  auto normaliser = [](const std::vector<glm::dvec2>& p) {
    glm::dvec2 c(0);
    for (const auto& q : p) c += q;
    c /= static_cast<double>(p.size());
    double d = 0;
    for (const auto& q : p) d += glm::length(q - c);
    d /= static_cast<double>(p.size());
    const double s = d > 0 ? std::sqrt(2.0) / d : 1.0;
    Eigen::Matrix3d T;
    T << s, 0, -s * c.x, 0, s, -s * c.y, 0, 0, 1;
    return T;
  };
  const Eigen::Matrix3d Ts = normaliser(src), Td = normaliser(dst);
  const size_t n = src.size();
  Eigen::MatrixXd A(2 * n, 9);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d s = Ts * Eigen::Vector3d(src[i].x, src[i].y, 1.0);
    const Eigen::Vector3d d = Td * Eigen::Vector3d(dst[i].x, dst[i].y, 1.0);
    const double x = s.x() / s.z(), y = s.y() / s.z(), u = d.x() / d.z(), v = d.y() / d.z();
    A.row(2 * i) << -x, -y, -1, 0, 0, 0, u * x, u * y, u;
    A.row(2 * i + 1) << 0, 0, 0, -x, -y, -1, v * x, v * y, v;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const auto sv = svd.singularValues();
  // A rank below 8 means the points do not determine a homography (collinear or repeated).
  if (sv(7) < 1e-10 * sv(0)) {
    *error = "the points do not determine a homography (three or more of them are collinear, or repeated)";
    return std::nullopt;
  }
  const Eigen::VectorXd hv = svd.matrixV().col(8);
  Eigen::Matrix3d Hn;
  Hn << hv(0), hv(1), hv(2), hv(3), hv(4), hv(5), hv(6), hv(7), hv(8);
  Eigen::Matrix3d Hm = Td.inverse() * Hn * Ts;
  Hm /= Hm(2, 2);
  Homography out{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[static_cast<size_t>(r * 3 + c)] = Hm(r, c);
  return out;
}

glm::dvec2 apply_homography(const Homography& h, const glm::dvec2& p) {
  const double x = h[0] * p.x + h[1] * p.y + h[2], y = h[3] * p.x + h[4] * p.y + h[5], w = h[6] * p.x + h[7] * p.y + h[8];
  return {x / w, y / w};
}

static bool rectify_into(const std::string& in, const std::string& out, const std::vector<glm::dvec2>& image_points,
                         const std::vector<glm::dvec2>& texture_points, int width, int height, std::string* error) {
  // The inverse map: texture -> image.
  auto Hinv = dlt(texture_points, image_points, error);
  if (!Hinv) return false;
  OIIO::ImageBuf src(in);
  if (!src.read(0, 0, true, OIIO::TypeDesc::FLOAT)) {
    *error = fmt::format("{}: cannot read: {}", in, src.geterror());
    return false;
  }
  std::string ext = fs::path(in).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  OIIO::ImageBuf lin = is_srgb_format(ext) ? OIIO::ImageBufAlgo::colorconvert(src, "sRGB", "linear") : src;
  const int sw = lin.spec().width, sh = lin.spec().height, nch = std::min(lin.spec().nchannels, 3);
  std::vector<float> pix(static_cast<size_t>(sw) * sh * lin.spec().nchannels);
  lin.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, pix.data());
  const int stride = lin.spec().nchannels;
  OIIO::ImageSpec os(width, height, 3, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf dst(os);
  std::vector<float> outpx(static_cast<size_t>(width) * height * 3, 0.0f);
  size_t outside = 0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const glm::dvec2 s = apply_homography(*Hinv, {x + 0.5, y + 0.5});
      const double fx = s.x - 0.5, fy = s.y - 0.5;
      const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= sw || y0 + 1 >= sh) {
        ++outside;
        continue;
      }
      const double tx = fx - x0, ty = fy - y0;
      for (int c = 0; c < 3; ++c) {
        auto P = [&](int a, int b) { return pix[(static_cast<size_t>(b) * sw + a) * stride + std::min(c, nch - 1)]; };
        const double v = (P(x0, y0) * (1 - tx) + P(x0 + 1, y0) * tx) * (1 - ty) + (P(x0, y0 + 1) * (1 - tx) + P(x0 + 1, y0 + 1) * tx) * ty;
        outpx[(static_cast<size_t>(y) * width + x) * 3 + c] = static_cast<float>(v);
      }
    }
  dst.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, outpx.data());
  std::string oext = fs::path(out).extension().string();
  std::transform(oext.begin(), oext.end(), oext.begin(), ::tolower);
  OIIO::ImageBuf enc = is_srgb_format(oext) ? OIIO::ImageBufAlgo::colorconvert(dst, "linear", "sRGB") : dst;
  support::AtomicFile file(out, support::AtomicFile::Extension::kKeep);
  if (!enc.write(file.temp_path().string(), is_srgb_format(oext) ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT)) {
    *error = fmt::format("cannot write {}: {}", out, enc.geterror());
    return false;
  }
  if (auto done = file.commit(); !done) {
    *error = done.message();
    return false;
  }
  if (outside > static_cast<size_t>(width) * height / 100)
    fmt::print(stderr, "roadlux btf rectify: {} texture pixels map outside the photograph and are black\n", outside);
  return true;
}

// The module boundary: one Result for each entry point.
Result<void> import_ubo2003(const ImportOptions& options, ImportResult* result) {
  std::string e;
  if (!import_into(options, result, &e)) return make_error(e);
  return {};
}

Result<Homography> homography_dlt(const std::vector<glm::dvec2>& src, const std::vector<glm::dvec2>& dst) {
  std::string e;
  auto h = dlt(src, dst, &e);
  if (!h) return make_error(e);
  return *h;
}

Result<void> rectify_image(const std::string& in, const std::string& out, const std::vector<glm::dvec2>& image_points,
                           const std::vector<glm::dvec2>& texture_points, int width, int height) {
  std::string e;
  if (!rectify_into(in, out, image_points, texture_points, width, height, &e)) return make_error(e);
  return {};
}

}  // namespace roadlux::btf
