// Writes the seed corpora of the libFuzzer targets that cannot be made with the roadlux CLI
// (envelopes, small IES and EULUMDAT files) into tests/fuzz/corpus/<target>/. Run by
// tests/fuzz/make_corpus.sh; the seeds are committed, so this runs only when they change.

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "../unit/photometry_test_util.hpp"
#include "roadlux/headlamps/photometry_io.hpp"
#include "roadlux/protocol/bench.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/scenarios/recording.hpp"

namespace fs = std::filesystem;
namespace pr = roadlux::protocol;
namespace v1 = roadlux::v1;
using roadlux::testing::IesSpec;
using roadlux::testing::range;

namespace {
void put(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << bytes;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  const fs::path root = argv[1];
  // Envelopes: a typical state, a night state with lamps, traffic and fog, and every request.
  put(root / "envelope", "typical-state", pr::encode(pr::typical_state(7)));
  v1::Envelope night = pr::typical_state(8);
  auto* s = night.mutable_state();
  s->mutable_sun()->mutable_direction()->set_elevation_rad(-0.2);
  s->mutable_sun()->set_clearness(0.5);
  s->mutable_weather()->set_fog_visibility_m(120);
  s->mutable_weather()->set_road_surface(v1::ROAD_SURFACE_WET);
  for (uint32_t id : {0u, 1u}) {
    auto* h = s->add_headlamps();
    h->set_id(id);
    h->set_on(true);
    h->set_beam(v1::BEAM_HIGH);
    h->set_dimming(0.5);
    h->set_levelling_deg(1);
  }
  for (uint32_t id : {1u, 2u}) {
    auto* t = s->add_traffic();
    t->set_id(id);
    t->set_lamps_on(true);
    pr::set_pose({80.0 * id, 1.75, 0}, {3.14159, 0, 0}, t->mutable_pose());
  }
  put(root / "envelope", "night-state", pr::encode(night));
  v1::Envelope utc = pr::typical_state(9);
  utc.mutable_state()->mutable_sun()->set_utc_unix_s(1.7e9);
  utc.mutable_state()->mutable_sun()->set_pressure_hpa(900);
  put(root / "envelope", "utc-state", pr::encode(utc));
  auto request = [&](const std::string& name, auto&& fill) {
    v1::Envelope e = pr::make_envelope(1);
    fill(*e.mutable_request());
    put(root / "envelope", name, pr::encode(e));
  };
  request("ping", [](v1::ControlRequest& r) { r.mutable_ping(); });
  request("stats", [](v1::ControlRequest& r) { r.mutable_stats(); });
  request("capture", [](v1::ControlRequest& r) {
    r.mutable_capture()->set_min_seq(3);
    r.mutable_capture()->set_timeout_s(2);
    r.mutable_capture()->set_format(v1::IMAGE_FORMAT_EXR);
  });
  request("load-scene", [](v1::ControlRequest& r) { r.mutable_load_scene()->set_path("scenes/a.json"); });
  request("reset-sequence", [](v1::ControlRequest& r) { r.mutable_reset_sequence(); });
  request("set-state", [&](v1::ControlRequest& r) { *r.mutable_set_state()->mutable_state() = night.state(); });

  // A recording of three states and a request, and the same with a torn tail.
  {
    fs::create_directories(root / "rlxr");
    const fs::path rec = root / "rlxr" / "drive.rlxr";
    fs::remove(rec);
    roadlux::scenarios::RecordingHeader h;
    h.scene_name = "country-road";
    h.tool = "make_seeds";
    h.created_utc = "2026-01-01T00:00:00Z";
    auto w = roadlux::scenarios::RecordingWriter::create(rec.string(), h);
    if (!w) {
      std::fprintf(stderr, "%s\n", w.message().c_str());
      return 1;
    }
    for (uint64_t i = 1; i <= 3; ++i) (void)(*w)->append(0.1 * static_cast<double>(i), pr::encode(pr::typical_state(i)));
    v1::Envelope load = pr::make_envelope(1);
    load.mutable_request()->mutable_load_scene()->set_path("a.json");
    (void)(*w)->append(0.3, pr::encode(load));
    w->reset();
    std::ifstream in(rec, std::ios::binary);
    std::string whole((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    put(root / "rlxr", "torn.rlxr", whole.substr(0, whole.size() - 5));
  }

  // Photometry: Type A and Type C, with and without a TILT table, and their EULUMDAT twins.
  IesSpec a;
  a.type = 3, a.h = range(-20, 20, 5), a.v = range(-10, 10, 2);
  a.cd = [](double h, double v) { return 1000 + 10 * h - 3 * v; };
  IesSpec c;
  c.type = 1, c.h = range(0, 90, 30), c.v = range(0, 90, 15), c.tilt = "TILT=INCLUDE", c.tilt_block = "1 2 0 90 1 0.5";
  c.cd = [](double h, double v) { return 500 + h + v; };
  IesSpec full = c;
  full.h = range(0, 330, 30), full.tilt = "TILT=NONE", full.tilt_block.clear();
  put(root / "ies", "type-a.ies", roadlux::testing::ies_text(a));
  put(root / "ies", "type-c-tilt.ies", roadlux::testing::ies_text(c));
  put(root / "ies", "type-c-full.ies", roadlux::testing::ies_text(full));
  for (const auto& [name, spec] : {std::pair{"quadrant.ldt", c}, {"full.ldt", full}}) {
    auto p = roadlux::headlamps::parse_ies(roadlux::testing::ies_text(spec), "seed.ies");
    if (!p) {
      std::fprintf(stderr, "%s\n", p.message().c_str());
      return 1;
    }
    put(root / "ldt", name, roadlux::headlamps::write_eulumdat(*p, 1000));
  }
  return 0;
}
