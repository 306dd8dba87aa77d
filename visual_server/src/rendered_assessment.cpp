#include "roadlux/visual_server/rendered_assessment.hpp"

#include <numbers>

#include <fmt/format.h>

#include "roadlux/support/atomic_file.hpp"
#include "roadlux/visual_server/gl_context.hpp"
#include "roadlux/visual_server/image_io.hpp"
#include "roadlux/visual_server/renderer.hpp"

namespace roadlux::visual_server {

namespace hl = roadlux::headlamps;

namespace {

// A straight road along +x from x = -100 m (so the mesh covers the grid) of rho = 1 everywhere.
scenarios::SceneDescription white_road() {
  scenarios::SceneDescription s = scenarios::builtin_scene();
  s.name = "assessment-white-road";
  s.road_start_enu = {-100.0, 0.0, 0.0};
  s.segments = {{scenarios::RoadSegment::Kind::kStraight, 400.0, 0.0}};
  for (scenarios::SurfaceMaterial& m : s.materials) m = {{1.0f, 1.0f, 1.0f}, 0.0f, 1.0f};
  s.sky_ambient = false;
  return s;
}

}  // namespace

Result<hl::IsoluxGrid> render_isolux(const hl::LampSet& set, hl::BeamRole role, const hl::IsoluxGrid& like,
                                     const std::string& exr_path) {
  if (like.nx < 2 || like.ny < 2 || like.nx > 8192 || like.ny > 8192) return make_error("isolux grid size out of range");
  const double step_x = (like.x1 - like.x0) / (like.nx - 1), step_y = (like.y1 - like.y0) / (like.ny - 1);
  // The image: y across (left of the vehicle on the left), x up; one pixel per node.
  const int w = like.ny, h = like.nx;
  auto gl = create_headless_context(w, h);
  if (!gl) return gl.error();
  auto made = Renderer::create(w, h, white_road());
  if (!made) return made.error();
  Renderer& r = **made;
  auto lamps = VehicleLamps::from_sets(set, set);
  if (!lamps) return lamps.error();
  r.set_lamps(*lamps);
  View v;
  v.world_from_vehicle = glm::dmat4(1.0);  // vehicle frame = world; the road at z = 0
  v.eye_point_vehicle = {0.5 * (like.x0 + like.x1), 0.5 * (like.y0 + like.y1), 50.0};
  v.vehicle_from_eye = glm::dmat3(glm::dvec3(0, 0, -1), glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0));
  v.orthographic = Orthographic{0.5 * w * step_y, 0.5 * h * step_x, 200.0};
  Lighting night;  // zero daylight
  FrameInputs in = frame_inputs(v, night, r.scene(), w, h);
  std::vector<LampInput> lit;
  for (const hl::MountedLamp& l : lamps->ego().lamps)
    if (l.role == role) lit.push_back(lamp_input(*lamps, lamps->ego(), l, glm::dmat4(1.0), 0.0, 1.0));
  if (lit.empty()) return make_error(fmt::format("{}: no lamp with beam \"{}\"", set.source, hl::role_name(role)));
  if (lit.size() > kMaxLitLamps) return make_error(fmt::format("{} lamps of one beam; the renderer lights at most {}", lit.size(), kMaxLitLamps));
  add_lamps(in, lit);
  if (auto done = r.render(in, true); !done) return done.error();
  const std::vector<float> rgb = r.read_linear_rgb();
  hl::IsoluxGrid g = like;
  std::vector<float> lx(rgb.size());
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const size_t p = (static_cast<size_t>(j) * w + i) * 3;
      const double e = std::numbers::pi * luminance({rgb[p], rgb[p + 1], rgb[p + 2]});
      // Row j from the top is x index nx-1-j; column i from the left is y index ny-1-i.
      g.lx[static_cast<size_t>(w - 1 - i) * like.nx + (h - 1 - j)] = e;
      lx[p] = lx[p + 1] = lx[p + 2] = static_cast<float>(e);
    }
  auto exr = encode_exr_rgb(lx, w, h);
  if (!exr) return exr.error();
  if (auto wr = support::write_file_atomically(exr_path, *exr); !wr) return wr.error();
  return g;
}

}  // namespace roadlux::visual_server
