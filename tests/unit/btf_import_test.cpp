// Measured import (UBO2003 image sets) and homography rectification.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/btf/import.hpp"

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include <OpenImageIO/imagebuf.h>

using namespace roadlux::btf;
namespace fs = std::filesystem;

namespace {
fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("roadlux-import-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
// The value every test image carries at pixel (x, y) (image rows top-down), channel c.
float pattern(size_t light, size_t view, int x, int y, int c) {
  return static_cast<float>(0.01 * (1 + light % 9) + 0.002 * (view % 13) + 0.05 * x + 0.03 * y + 0.001 * c);
}
void write_set(const fs::path& dir, int w, int h, const std::string& sep, const std::string& ext) {
  const auto dirs = ubo2003_directions();
  for (size_t l = 0; l < dirs.size(); ++l)
    for (size_t v = 0; v < dirs.size(); ++v) {
      std::vector<float> px(static_cast<size_t>(w) * h * 3);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          for (int c = 0; c < 3; ++c) px[(static_cast<size_t>(y) * w + x) * 3 + c] = pattern(l, v, x, y, c);
      OIIO::ImageBuf b(OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT), px.data());
      const std::string name = fmt::format("tl{:03}{}pl{:03}{}tv{:03}{}pv{:03}.{}", static_cast<int>(dirs[l].theta_deg), sep,
                                           static_cast<int>(dirs[l].phi_deg), sep, static_cast<int>(dirs[v].theta_deg), sep,
                                           static_cast<int>(dirs[v].phi_deg), ext);
      ASSERT_TRUE(b.write((dir / name).string(), OIIO::TypeDesc::FLOAT)) << name;
    }
}
}  // namespace

TEST(BtfImportTest, Ubo2003SetImportsTexelMajorAndScaled) {
  const fs::path dir = fresh_dir("set");
  write_set(dir, 4, 3, "_", "exr");  // the older underscore spelling, linear EXR
  ImportOptions o;
  o.dir = dir.string();
  o.out = (dir / "out.btf").string();
  o.scale = 2.0;
  o.half = false;
  o.max_strip_bytes = 1;  // one texel row per strip: exercises the streaming
  ImportResult r;
  std::string err;
  {
    const auto done = import_ubo2003(o, &r);
    ASSERT_TRUE(done) << done.message();
  }
  EXPECT_EQ(r.images, 6561u);
  auto b = read_btf(o.out);
  ASSERT_TRUE(b) << b.message();
  EXPECT_EQ(b->header.width, 4);
  EXPECT_EQ(b->header.height, 3);
  for (size_t l : {0ul, 17ul, 80ul})
    for (size_t v : {0ul, 40ul, 80ul})
      for (int x = 0; x < 4; ++x)
        for (int ty = 0; ty < 3; ++ty) {
          const int img_row = 2 - ty;  // texture y runs up, image rows down
          EXPECT_FLOAT_EQ(b->at(static_cast<size_t>(ty) * 4 + x, l, v, 1), 2.0f * pattern(l, v, x, img_row, 1));
        }
}

TEST(BtfImportTest, MissingImagesAreListedByName) {
  const fs::path dir = fresh_dir("missing");
  write_set(dir, 2, 2, " ", "exr");
  fs::remove(dir / "tl015 pl060 tv075 pv345.exr");
  fs::remove(dir / "tl075 pl000 tv000 pv000.exr");
  ImportOptions o;
  o.dir = dir.string();
  o.out = (dir / "out.btf").string();
  ImportResult r;
  std::string err;
  {
    const auto failed = import_ubo2003(o, &r);
    EXPECT_FALSE(failed);
    err = failed.message();
  }
  EXPECT_EQ(r.missing.size(), 2u);
  EXPECT_NE(err.find("2 of the 6561 UBO2003 images are missing"), std::string::npos) << err;
  EXPECT_NE(err.find("tl015 pl060 tv075 pv345"), std::string::npos) << err;
  EXPECT_NE(err.find("tl075 pl000 tv000 pv000"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(o.out));
}

TEST(BtfImportTest, NamesParseInAllSpellings) {
  EXPECT_EQ(*parse_ubo_name("tl015 pl000 tv060 pv000.jpg"), (std::array<int, 4>{15, 0, 60, 0}));
  EXPECT_EQ(*parse_ubo_name("tl075_pl345_tv000_pv000.JPG"), (std::array<int, 4>{75, 345, 0, 0}));
  EXPECT_EQ(*parse_ubo_name("tl30pl90tv45pv180.png"), (std::array<int, 4>{30, 90, 45, 180}));
  EXPECT_FALSE(parse_ubo_name("readme.txt"));
}

TEST(HomographyTest, NormalisedDltRecoversAKnownHomography) {
  const Homography H{1.2, 0.1, 30, -0.05, 0.9, 12, 1e-4, -2e-4, 1};
  std::vector<glm::dvec2> src{{0, 0}, {640, 0}, {640, 480}, {0, 480}}, dst;
  for (const auto& p : src) dst.push_back(apply_homography(H, p));
  std::string err;
  auto h4 = homography_dlt(src, dst);
  ASSERT_TRUE(h4) << h4.message();
  for (size_t i = 0; i < 9; ++i) EXPECT_NEAR((*h4)[i], H[i], 1e-9 * (1 + std::abs(H[i])));
  // More points (markers): least squares, still exact without noise.
  for (double x : {100.0, 333.0, 512.0})
    for (double y : {50.0, 250.0}) src.push_back({x, y}), dst.push_back(apply_homography(H, {x, y}));
  auto hn = homography_dlt(src, dst);
  ASSERT_TRUE(hn) << hn.message();
  for (const auto& p : src) EXPECT_NEAR(glm::length(apply_homography(*hn, p) - apply_homography(H, p)), 0.0, 1e-7);
  // Collinear points determine nothing.
  {
    const auto failed = homography_dlt({{0, 0}, {1, 1}, {2, 2}, {3, 3}}, {{0, 0}, {1, 1}, {2, 2}, {3, 3}});
    EXPECT_FALSE(failed);
    err = failed.message();
  }
  EXPECT_NE(err.find("collinear"), std::string::npos);
}

TEST(HomographyTest, RectifyUndoesAPerspectivePhotograph) {
  // A "photograph" of a texture whose value is u + 2 v (texture pixel coordinates), taken
  // through a known perspective map; rectified back it must give u + 2 v again.
  const fs::path dir = fresh_dir("rectify");
  const int S = 64;
  const Homography H{1.5, 0.2, 20, 0.05, 1.1, 15, 0.002, 0.001, 1};  // texture -> photo
  std::vector<glm::dvec2> tex{{0, 0}, {S, 0}, {S, S}, {0, S}}, img;
  for (const auto& t : tex) img.push_back(apply_homography(H, t));
  std::string err;
  auto Hinv = homography_dlt(img, tex);  // photo -> texture
  ASSERT_TRUE(Hinv) << Hinv.message();
  const int W = 200, Ht = 200;
  std::vector<float> px(static_cast<size_t>(W) * Ht * 3, 0.0f);
  for (int y = 0; y < Ht; ++y)
    for (int x = 0; x < W; ++x) {
      const glm::dvec2 t = apply_homography(*Hinv, {x + 0.5, y + 0.5});
      for (int c = 0; c < 3; ++c) px[(static_cast<size_t>(y) * W + x) * 3 + c] = static_cast<float>(t.x + 2 * t.y);
    }
  OIIO::ImageBuf photo(OIIO::ImageSpec(W, Ht, 3, OIIO::TypeDesc::FLOAT), px.data());
  ASSERT_TRUE(photo.write((dir / "photo.exr").string()));
  {
    const auto done = rectify_image((dir / "photo.exr").string(), (dir / "tex.exr").string(), img, tex, S, S);
    ASSERT_TRUE(done) << done.message();
  }
  OIIO::ImageBuf out((dir / "tex.exr").string());
  ASSERT_TRUE(out.read(0, 0, true, OIIO::TypeDesc::FLOAT));
  double worst = 0;
  for (int v = 2; v < S - 2; ++v)
    for (int u = 2; u < S - 2; ++u) {
      float val = 0;
      out.getpixel(u, v, &val, 1);
      worst = std::max(worst, std::abs(val - (u + 0.5 + 2 * (v + 0.5))));
    }
  // Bilinear resampling of a field that is not linear in photo pixels (the perspective bends
  // it): error well below a texel's worth of the pattern (3 per texel).
  EXPECT_LT(worst, 0.2);
}
