#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/protocol/validate.hpp"

namespace pr = roadlux::protocol;
using roadlux::v1::FrameState;

namespace {
FrameState good_state() {
  FrameState s;
  pr::set_pose({10, 20, 0}, {0.5, 0, 0}, s.mutable_ego_pose());
  s.mutable_sun()->mutable_direction()->set_azimuth_rad(3.0);
  s.mutable_sun()->mutable_direction()->set_elevation_rad(0.4);
  auto* l = s.add_headlamps();
  l->set_id(0);
  l->set_on(true);
  l->set_dimming(0.5);
  return s;
}

bool mentions(const std::vector<pr::Problem>& ps, const std::string& field) {
  for (const auto& p : ps)
    if (p.field == field) return true;
  return false;
}
}  // namespace

TEST(ValidateTest, GoodStateHasNoProblems) {
  const auto ps = pr::validate_state(good_state(), {});
  EXPECT_TRUE(ps.empty()) << pr::format_problems(ps);
}

TEST(ValidateTest, ListsEveryProblemNotJustTheFirst) {
  FrameState s = good_state();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.mutable_ego_pose()->mutable_position()->set_x(nan);
  s.mutable_ego_pose()->mutable_orientation()->set_w(2.0);  // |q| != 1
  s.mutable_sun()->mutable_direction()->set_elevation_rad(3.0);
  s.mutable_weather()->set_fog_visibility_m(0.2);
  s.mutable_headlamps(0)->set_id(9);
  s.mutable_headlamps(0)->set_dimming(std::numeric_limits<double>::infinity());
  const auto ps = pr::validate_state(s, {});
  EXPECT_TRUE(mentions(ps, "state.ego_pose.position.x"));
  EXPECT_TRUE(mentions(ps, "state.ego_pose.orientation"));
  EXPECT_TRUE(mentions(ps, "state.sun.direction.elevation_rad"));
  EXPECT_TRUE(mentions(ps, "state.weather.fog_visibility_m"));
  EXPECT_TRUE(mentions(ps, "state.headlamps[0].id"));
  EXPECT_TRUE(mentions(ps, "state.headlamps[0].dimming"));
  EXPECT_EQ(ps.size(), 6u) << pr::format_problems(ps);
  const std::string text = pr::format_problems(ps);
  EXPECT_NE(text.find("unknown lamp id 9"), std::string::npos) << text;
  EXPECT_NE(text.find("finite"), std::string::npos) << text;
}

TEST(ValidateTest, QuaternionToleranceIsOneInAThousand) {
  FrameState s = good_state();
  auto* q = s.mutable_ego_pose()->mutable_orientation();
  q->set_w(q->w() * 1.0009);  // |q| just within
  EXPECT_TRUE(pr::validate_state(s, {}).empty());
  q->set_w(q->w() * 1.01);
  EXPECT_FALSE(pr::validate_state(s, {}).empty());
}

TEST(ValidateTest, MissingPoseAndDuplicateIdsAreProblems) {
  FrameState s;
  EXPECT_TRUE(mentions(pr::validate_state(s, {}), "state.ego_pose"));
  s = good_state();
  s.add_headlamps()->set_id(0);
  for (int i = 0; i < 2; ++i) {
    auto* v = s.add_traffic();
    v->set_id(4);
    pr::set_pose({1, 1, 0}, {}, v->mutable_pose());
  }
  const auto ps = pr::validate_state(s, {});
  EXPECT_TRUE(mentions(ps, "state.headlamps[1].id"));
  EXPECT_TRUE(mentions(ps, "state.traffic[1].id"));
}

TEST(ValidateTest, VisibilityFromOneMetreUpIsAccepted) {
  FrameState s = good_state();
  for (double v : {1.0, 50.0, 40000.0, 1e6}) {
    s.mutable_weather()->set_fog_visibility_m(v);
    EXPECT_TRUE(pr::validate_state(s, {}).empty()) << v;
  }
  s.mutable_weather()->set_fog_visibility_m(0.99);
  EXPECT_FALSE(pr::validate_state(s, {}).empty());
}

TEST(ValidateTest, EnvelopeChecksVersionAndSimTime) {
  roadlux::v1::Envelope e = pr::make_envelope(1, std::numeric_limits<double>::infinity());
  e.set_protocol_version(7);
  *e.mutable_state() = good_state();
  const auto ps = pr::validate_envelope(e, {});
  EXPECT_TRUE(mentions(ps, "protocol_version"));
  EXPECT_TRUE(mentions(ps, "sim_time_s"));
}

TEST(ValidateTest, ControlRequestsAreChecked) {
  roadlux::v1::ControlRequest r;
  EXPECT_FALSE(pr::validate_request(r, {}).empty());  // nothing set
  r.mutable_capture()->set_timeout_s(-1);
  EXPECT_TRUE(mentions(pr::validate_request(r, {}), "request.capture.timeout_s"));
  r.mutable_upload_photometry()->set_lamp_id(5);
  const auto ps = pr::validate_request(r, {});
  EXPECT_TRUE(mentions(ps, "request.upload_photometry.lamp_id"));
  EXPECT_TRUE(mentions(ps, "request.upload_photometry.format"));
  EXPECT_TRUE(mentions(ps, "request.upload_photometry.data"));
}

TEST(ValidateTest, HugeTrafficFindsEveryRepeatedIdWithABoundedMessage) {
  // Within the bound: every repeated id and missing pose is found, the text stays short.
  FrameState s;
  pr::set_pose({0, 0, 0}, {0, 0, 0}, s.mutable_ego_pose());
  for (int i = 0; i < pr::kMaxTrafficVehicles; ++i) s.add_traffic()->set_id(static_cast<uint32_t>(i % 1000));
  auto problems = pr::validate_state(s, pr::ValidationContext{});
  size_t dup = 0;
  for (const auto& p : problems) dup += p.message.find("appears twice") != std::string::npos;
  EXPECT_EQ(dup, static_cast<size_t>(pr::kMaxTrafficVehicles) - 1000u);
  const std::string text = pr::format_problems(problems);
  EXPECT_LT(text.size(), 4000u);
  EXPECT_NE(text.find(std::to_string(problems.size() - pr::kMaxProblemsShown) + " more problems"), std::string::npos);
  // The crafted case of the reliability issue: 177 485 pose-less vehicles in one 1 MiB state
  // took 8.8 s (a linear search per vehicle), then 0.3 s and 500 000 problems once sorted; now
  // the count alone refuses it, with one problem.
  for (int i = pr::kMaxTrafficVehicles; i < 177485; ++i) s.add_traffic()->set_id(static_cast<uint32_t>(i % 1000));
  problems = pr::validate_state(s, pr::ValidationContext{});
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].field, "state.traffic");
  EXPECT_NE(problems[0].message.find("177485 vehicles, at most 4096"), std::string::npos) << problems[0].message;
  s.clear_traffic();
  for (int i = 0; i <= pr::kMaxHeadlampUnits; ++i) s.add_headlamps()->set_id(static_cast<uint32_t>(i));
  problems = pr::validate_state(s, pr::ValidationContext{});
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].field, "state.headlamps");
}
