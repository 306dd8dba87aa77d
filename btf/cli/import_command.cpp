// roadlux btf import / rectify: measured BTFs and a user's own photographs.

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "roadlux/btf/cli.hpp"
#include "roadlux/btf/import.hpp"
#include "roadlux/support/progress.hpp"

namespace roadlux::btf {

void add_import_commands(CLI::App& btf) {
  {
    struct O {
      std::string dir, out;
      double scale = 1.0;
      bool as_float = false;
    };
    auto o = std::make_shared<O>();
    auto* c = btf.add_subcommand("import", "Import a measured image set (Bonn UBO2003) into a .btf");
    c->footer("Images named \"tl015 pl000 tv060 pv000.jpg\" (or with '_' or nothing between the fields), 81 x 81 of them.\n"
              "sRGB images (JPEG, PNG, TIFF, BMP) are decoded to linear; --scale turns linear values into B (sr^-1).");
    c->add_option("--ubo2003", o->dir, "Directory of the image set")->required()->check(CLI::ExistingDirectory);
    c->add_option("--scale", o->scale, "Absolute calibration: B = scale x linear pixel value")->capture_default_str();
    c->add_flag("--float", o->as_float, "Store float32 values (default half)");
    c->add_option("-o,--out", o->out, "Output .btf")->required();
    c->callback([o] {
      ImportOptions io;
      io.dir = o->dir;
      io.out = o->out;
      io.scale = o->scale;
      io.half = !o->as_float;
      support::ProgressBar bar("import");
      io.progress = [&](double d, double t) { bar.update(d, t); };
      ImportResult r;
      if (auto done = import_ubo2003(io, &r); !done) throw CLI::RuntimeError("roadlux btf import: " + done.message(), 2);
      fmt::print("{}: {} images of {}x{} imported\n", o->out, r.images, r.width, r.height);
    });
  }
  {
    struct O {
      std::string in, out;
      std::vector<double> points, texture_points;
      int size = 256;
    };
    auto o = std::make_shared<O>();
    auto* c = btf.add_subcommand("rectify", "Register a photograph into texture space with a homography (normalised DLT)");
    c->footer("--points are image pixel coordinates (x right, y down). With 4 points and no --texture-points they map to\n"
              "the texture's corners top-left, top-right, bottom-right, bottom-left. More points (markers) with their\n"
              "--texture-points give a least-squares fit.");
    c->add_option("image", o->in, "Photograph")->required()->check(CLI::ExistingFile);
    c->add_option("--points", o->points, "X1,Y1,X2,Y2,... in the photograph")->delimiter(',')->required();
    c->add_option("--texture-points", o->texture_points, "U1,V1,... in the output texture (pixels)")->delimiter(',');
    c->add_option("--size", o->size, "Output size (square), pixels")->capture_default_str()->check(CLI::Range(2, 16384));
    c->add_option("-o,--out", o->out, "Output image (.exr linear, .png sRGB)")->required();
    c->callback([o] {
      if (o->points.size() % 2 || o->points.size() < 8)
        throw CLI::RuntimeError("roadlux btf rectify: --points needs at least 4 x,y pairs", 2);
      std::vector<glm::dvec2> img, tex;
      for (size_t i = 0; i + 1 < o->points.size(); i += 2) img.push_back({o->points[i], o->points[i + 1]});
      const double s = o->size;
      if (o->texture_points.empty()) {
        if (img.size() != 4) throw CLI::RuntimeError("roadlux btf rectify: more than 4 points need --texture-points", 2);
        tex = {{0, 0}, {s, 0}, {s, s}, {0, s}};
      } else {
        if (o->texture_points.size() != o->points.size())
          throw CLI::RuntimeError("roadlux btf rectify: --texture-points must pair up with --points", 2);
        for (size_t i = 0; i + 1 < o->texture_points.size(); i += 2) tex.push_back({o->texture_points[i], o->texture_points[i + 1]});
      }
      if (auto done = rectify_image(o->in, o->out, img, tex, o->size, o->size); !done)
        throw CLI::RuntimeError("roadlux btf rectify: " + done.message(), 2);
      fmt::print("{}: {}x{} texture from {}\n", o->out, o->size, o->size, o->in);
    });
  }
}

}  // namespace roadlux::btf
