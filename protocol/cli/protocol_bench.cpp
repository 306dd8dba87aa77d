// roadlux bench codec: messages decoded and validated per second, against a bare protobuf parse.

#include <chrono>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/protocol/bench.hpp"
#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/validate.hpp"

namespace roadlux::protocol {

using Clock = std::chrono::steady_clock;

v1::Envelope typical_state(uint64_t seq) {
  v1::Envelope env = make_envelope(seq, seq / 60.0);
  auto* s = env.mutable_state();
  set_pose({100.0 + seq, 2.0, 0.0}, {0.1, 0.0, 0.0}, s->mutable_ego_pose());
  s->mutable_sun()->mutable_direction()->set_azimuth_rad(3.0);
  s->mutable_sun()->mutable_direction()->set_elevation_rad(0.5);
  s->mutable_weather()->set_road_surface(v1::ROAD_SURFACE_DRY);
  for (uint32_t id : {0u, 1u}) {
    auto* l = s->add_headlamps();
    l->set_id(id);
    l->set_on(true);
    l->set_beam(v1::BEAM_LOW);
    l->set_dimming(1.0);
  }
  for (uint32_t i = 0; i < 8; ++i) {
    auto* t = s->add_traffic();
    t->set_id(i);
    set_pose({200.0 + 20 * i, -2.0, 0.0}, {3.1, 0, 0}, t->mutable_pose());
    t->set_lamps_on(true);
  }
  return env;
}

namespace {

int bench_codec(int n, bool json) {
  const std::string bytes = encode(typical_state(42));
  ValidationContext ctx;
  // Baseline: a bare protobuf parse of the same bytes.
  auto t0 = Clock::now();
  size_t sink = 0;
  for (int i = 0; i < n; ++i) {
    v1::Envelope e;
    sink += e.ParseFromString(bytes) ? e.state().traffic_size() : 0;
  }
  const double parse_s = std::chrono::duration<double>(Clock::now() - t0).count();
  t0 = Clock::now();
  for (int i = 0; i < n; ++i) {
    auto d = decode(bytes.data(), bytes.size(), kMaxStateMessageBytes);
    sink += d ? validate_envelope(*d, ctx).size() : 1;
  }
  const double full_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const double rate = n / full_s, parse_rate = n / parse_s;
  if (json) {
    fmt::print("{}\n", nlohmann::json{{"message_bytes", bytes.size()}, {"decode_validate_per_s", rate},
                                      {"parse_only_per_s", parse_rate}, {"ratio_to_parse", parse_s / full_s}}
                           .dump());
  } else {
    fmt::print("codec: {}-byte state (2 lamps, 8 traffic vehicles), {} messages\n", bytes.size(), n);
    fmt::print("  decode + validate: {:.0f} msg/s ({:.2f} us each)\n", rate, 1e6 / rate);
    fmt::print("  protobuf parse only (baseline): {:.0f} msg/s; validation costs {:.0f} % on top\n", parse_rate,
               100.0 * (full_s / parse_s - 1.0));
  }
  return sink == 0xffffffff ? 1 : 0;
}

}  // namespace

void add_protocol_bench_commands(CLI::App& bench) {
  auto n = std::make_shared<int>(200000);
  auto* codec = bench.add_subcommand("codec", "Messages decoded and validated per second");
  codec->add_option("-n", *n, "Messages")->capture_default_str();
  codec->fallthrough();  // `bench codec --json` as well as `bench --json codec`
  codec->callback([n, codec] {
    if (int rc = bench_codec(*n, codec->get_parent()->count("--json") > 0)) throw CLI::RuntimeError(rc);
  });
}

}  // namespace roadlux::protocol
