// scenario import: OSI traces (the shipped ones, written by the official OSI Python bindings,
// and crafted ones written here with the C++ classes protoc makes from OSI's descriptors) and
// esmini CSV logs in the layout esmini's CSV_Logger writes. Every expected number is worked
// out by hand from the values tests/data/osi/make_traces.py puts in.

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "osi3/osi_groundtruth.pb.h"
#include "roadlux/protocol/pose.hpp"
#include "roadlux/scenarios/import.hpp"

namespace fs = std::filesystem;
using namespace roadlux;
using namespace roadlux::scenarios;

namespace {

constexpr double kPi = std::numbers::pi;
const std::string kData = ROADLUX_TEST_DATA;
const std::string kNight = kData + "/osi/20261213T000000Z_sv_380_6302_60_night-oncoming.osi";
const std::string kDusk = kData + "/osi/20261213T000000Z_gt_380_6302_20_dusk.osi";

struct Collected {
  std::vector<double> times;
  std::vector<v1::FrameState> states;
  StateSink sink() {
    return [this](double t, const v1::FrameState& s) -> Result<void> {
      times.push_back(t);
      states.push_back(s);
      return {};
    };
  }
};

// Per process: ctest runs the tests of this file in parallel processes, and three of them write
// drive.csv (one removed it while another read it: CI failed once so).
fs::path fresh(const std::string& name) {
  const fs::path p = fs::path(::testing::TempDir()) / (std::to_string(::getpid()) + "-" + name);
  fs::remove(p);
  return p;
}

std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void spit(const fs::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary);
  f << bytes;
}

// The trace framing: a 4-byte little-endian length before each message.
std::string frame(const std::string& message) {
  const uint32_t n = static_cast<uint32_t>(message.size());
  std::string out{char(n & 0xff), char((n >> 8) & 0xff), char((n >> 16) & 0xff), char((n >> 24) & 0xff)};
  return out + message;
}

osi3::GroundTruth crafted_gt(double t, uint32_t major = 3) {
  osi3::GroundTruth gt;
  gt.mutable_version()->set_version_major(major);
  gt.mutable_version()->set_version_minor(8);
  gt.mutable_timestamp()->set_seconds(static_cast<int64_t>(std::floor(t)));
  gt.mutable_timestamp()->set_nanos(static_cast<uint32_t>(std::lround((t - std::floor(t)) * 1e9)));
  gt.mutable_host_vehicle_id()->set_value(5);
  auto* o = gt.add_moving_object();
  o->mutable_id()->set_value(5);
  o->set_type(osi3::MovingObject::TYPE_VEHICLE);
  o->mutable_base()->mutable_dimension()->set_length(4.0);
  o->mutable_base()->mutable_dimension()->set_height(1.5);
  o->mutable_base()->mutable_position()->set_x(10 * t);
  o->mutable_base()->mutable_position()->set_y(0);
  o->mutable_base()->mutable_position()->set_z(0.75);
  o->mutable_base()->mutable_orientation()->set_yaw(0);
  return gt;
}

// The world-frame point of a vehicle-frame offset d from a box centre c, by the rotation
// matrix Rz(yaw) Ry(pitch) written out (independent of the quaternion code under test).
glm::dvec3 rotate(double yaw, double pitch, glm::dvec3 d) {
  const double cy = std::cos(yaw), sy = std::sin(yaw), cp = std::cos(pitch), sp = std::sin(pitch);
  return {cy * cp * d.x - sy * d.y + cy * sp * d.z, sy * cp * d.x + cy * d.y + sy * sp * d.z, -sp * d.x + cp * d.z};
}

}  // namespace

TEST(OsiImportTest, AzimuthTurnsFromCounterClockwiseToClockwise) {
  // OSI: 0 north, pi/2 west, pi south, 3pi/2 east. roadlux: 0 north, pi/2 east.
  EXPECT_NEAR(osi_azimuth_to_roadlux(0.0), 0.0, 1e-12);
  EXPECT_NEAR(osi_azimuth_to_roadlux(kPi / 2), 3 * kPi / 2, 1e-12);  // west
  EXPECT_NEAR(osi_azimuth_to_roadlux(kPi), kPi, 1e-12);              // south
  EXPECT_NEAR(osi_azimuth_to_roadlux(3 * kPi / 2), kPi / 2, 1e-12);  // east
  EXPECT_NEAR(osi_azimuth_to_roadlux(-kPi / 2), kPi / 2, 1e-12);     // -pi/2 is east too
  const double full = osi_azimuth_to_roadlux(2 * kPi);
  EXPECT_GE(full, 0.0);
  EXPECT_LT(full, 2 * kPi);
  EXPECT_NEAR(std::min(full, 2 * kPi - full), 0.0, 1e-12);
}

TEST(OsiImportTest, FogAndPrecipitationClassesBecomeRepresentativeValues) {
  EXPECT_NEAR(*osi_fog_visibility_m(osi3::EnvironmentalConditions::FOG_THICK), 100.0, 1e-9);  // [50, 200)
  EXPECT_NEAR(*osi_fog_visibility_m(osi3::EnvironmentalConditions::FOG_LIGHT), 447.2136, 1e-3);
  EXPECT_NEAR(*osi_fog_visibility_m(osi3::EnvironmentalConditions::FOG_DENSE), 25.0, 1e-9);
  EXPECT_FALSE(osi_fog_visibility_m(osi3::EnvironmentalConditions::FOG_EXCELLENT_VISIBILITY));
  EXPECT_FALSE(osi_fog_visibility_m(osi3::EnvironmentalConditions::FOG_UNKNOWN));
  EXPECT_NEAR(*osi_precipitation_mm_per_h(osi3::EnvironmentalConditions::PRECIPITATION_MODERATE), std::sqrt(1.9 * 8.1), 1e-12);
  EXPECT_FALSE(osi_precipitation_mm_per_h(osi3::EnvironmentalConditions::PRECIPITATION_NONE));
}

TEST(OsiImportTest, SensorViewTraceMapsPosesLampsSunFogRainAndWetness) {
  Collected c;
  ImportOptions opt;
  opt.base.mutable_eye_point()->set_z(1.2);  // a template field the trace does not carry
  auto r = import_osi_trace(kNight, opt, c.sink());
  ASSERT_TRUE(r) << r.message();
  EXPECT_EQ(r->source, "OSI 3.8.0 SensorView");
  EXPECT_FALSE(r->truncated);
  ASSERT_EQ(c.states.size(), 60u);
  EXPECT_NEAR(c.times.front(), 10.0, 1e-9);
  EXPECT_NEAR(c.times.back(), 12.95, 1e-9);

  for (size_t i : {size_t(0), size_t(59)}) {  // message 59 relies on static data of message 0
    const v1::FrameState& s = c.states[i];
    const double dist = 20.0 * 0.05 * static_cast<double>(i);
    // Host: box centre + R (bbcenter_to_rear.xy, -height/2) is the ground under the rear axle.
    const glm::dvec3 centre(100.0 + dist * std::cos(0.3), 50.0 + dist * std::sin(0.3), 0.725);
    const glm::dvec3 ref = centre + rotate(0.3, 0.01, {-1.35, 0.0, -0.725});
    EXPECT_NEAR(s.ego_pose().position().x(), ref.x, 1e-9) << i;
    EXPECT_NEAR(s.ego_pose().position().y(), ref.y, 1e-9) << i;
    EXPECT_NEAR(s.ego_pose().position().z(), ref.z, 1e-9) << i;
    const auto ypr = protocol::ypr_from_quat(protocol::to_glm(s.ego_pose().orientation()));
    EXPECT_NEAR(ypr.yaw_rad, 0.3, 1e-9);
    EXPECT_NEAR(ypr.pitch_rad, 0.01, 1e-9);
    EXPECT_NEAR(s.eye_point().z(), 1.2, 0);

    // The oncoming car (no bbcenter_to_rear: 0.3 lengths behind the centre, heading -x) and
    // not the pedestrian.
    ASSERT_EQ(s.traffic_size(), 1);
    EXPECT_EQ(s.traffic(0).id(), 2u);
    EXPECT_TRUE(s.traffic(0).lamps_on());
    EXPECT_NEAR(s.traffic(0).pose().position().x(), 250.0 - dist + 0.3 * 4.6, 1e-9);
    EXPECT_NEAR(s.traffic(0).pose().position().y(), 93.0, 1e-9);
    EXPECT_NEAR(s.traffic(0).pose().position().z(), 0.0, 1e-9);

    // Low beams on both units.
    ASSERT_EQ(s.headlamps_size(), 2);
    for (const auto& h : s.headlamps()) {
      EXPECT_TRUE(h.on());
      EXPECT_EQ(h.beam(), v1::BEAM_LOW);
    }
    // OSI's west (pi/2 counter-clockwise) is roadlux's 3pi/2; below the horizon.
    ASSERT_TRUE(s.sun().has_direction());
    EXPECT_NEAR(s.sun().direction().azimuth_rad(), 3 * kPi / 2, 1e-12);
    EXPECT_NEAR(s.sun().direction().elevation_rad(), -0.2, 1e-12);
    // Thick fog, moderate rain above freezing, the host lane's 0.5 mm film (not lane 11's 2 mm).
    EXPECT_NEAR(s.weather().fog_visibility_m(), 100.0, 1e-9);
    EXPECT_EQ(s.weather().precipitation(), v1::PRECIPITATION_RAIN);
    EXPECT_NEAR(s.weather().precipitation_rate_mm_per_h(), std::sqrt(1.9 * 8.1), 1e-12);
    EXPECT_EQ(s.weather().road_surface(), v1::ROAD_SURFACE_WET);
    EXPECT_NEAR(s.weather().water_film_depth_m(), 0.0005, 1e-12);
  }
  EXPECT_EQ(r->notes.count("moving objects that are not vehicles (pedestrians, animals, ...) left out"), 1u);
}

TEST(OsiImportTest, GroundTruthTraceTakesTheSunFromTheTimeAndClearsFog) {
  Collected c;
  ImportOptions opt;
  opt.base.mutable_weather()->set_fog_visibility_m(50);  // the template's fog, cleared by "excellent visibility"
  auto r = import_osi_trace(kDusk, opt, c.sink());
  ASSERT_TRUE(r) << r.message();
  EXPECT_EQ(r->source, "OSI 3.8.0 GroundTruth");
  ASSERT_EQ(c.states.size(), 20u);
  EXPECT_NEAR(c.times[13], 1.3, 1e-9);
  const auto& s = c.states[13];
  EXPECT_EQ(s.sun().source_case(), v1::Sun::kUtcUnixS);
  EXPECT_EQ(s.sun().utc_unix_s(), 1797100001.0);
  EXPECT_FALSE(s.weather().has_fog_visibility_m());
  EXPECT_EQ(s.weather().precipitation(), v1::PRECIPITATION_NONE);
  EXPECT_EQ(s.traffic_size(), 0);
  ASSERT_EQ(s.headlamps_size(), 2);
  EXPECT_EQ(s.headlamps(0).beam(), v1::BEAM_HIGH);
  EXPECT_NEAR(s.ego_pose().position().x(), 3.0 * 13 - 1.4, 1e-9);
  EXPECT_NEAR(s.ego_pose().position().z(), 0.0, 1e-9);
}

TEST(OsiImportTest, OffsetMovesEveryPosition) {
  Collected plain, moved;
  ImportOptions opt;
  ASSERT_TRUE(import_osi_trace(kNight, opt, plain.sink()));
  opt.offset_m = {100.0, 50.0, 1.0};
  ASSERT_TRUE(import_osi_trace(kNight, opt, moved.sink()));
  EXPECT_NEAR(moved.states[7].ego_pose().position().x(), plain.states[7].ego_pose().position().x() - 100.0, 1e-9);
  EXPECT_NEAR(moved.states[7].traffic(0).pose().position().z(), plain.states[7].traffic(0).pose().position().z() - 1.0, 1e-9);
}

TEST(OsiImportTest, TheNameSaysTheMessageType) {
  EXPECT_EQ(*osi_type_from_name("/x/20210818T150542Z_sv_312_3200_500_test.osi"), OsiMessageType::kSensorView);
  EXPECT_EQ(*osi_type_from_name("20210818T150542Z_gt_312_3200_500_test.osi"), OsiMessageType::kGroundTruth);
  auto sd = osi_type_from_name("20210818T150542Z_sd_312_3200_500_test.osi");
  ASSERT_FALSE(sd);
  EXPECT_NE(sd.message().find("SensorData"), std::string::npos) << sd.message();
  auto none = osi_type_from_name("drive.osi");
  ASSERT_FALSE(none);
  EXPECT_NE(none.message().find("--osi-type"), std::string::npos) << none.message();
  auto mcap = import_osi_trace("drive_sv_.mcap", {}, [](double, const v1::FrameState&) -> Result<void> { return {}; });
  ASSERT_FALSE(mcap);
  EXPECT_NE(mcap.message().find("MCAP"), std::string::npos);
}

TEST(OsiImportTest, AnUnsupportedVersionSaysWhichItIs) {
  const fs::path p = fresh("v4_gt_.osi");
  spit(p, frame(crafted_gt(0.0, 4).SerializeAsString()));
  Collected c;
  auto r = import_osi_trace(p.string(), {}, c.sink());
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("OSI 4.8.0"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("3.x"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find(p.string()), std::string::npos) << r.message();
}

TEST(OsiImportTest, AFaultMidTraceKeepsEverythingBeforeItAndSaysWhere) {
  std::string bytes;
  std::vector<uint64_t> offsets;
  for (int i = 0; i < 5; ++i) {
    offsets.push_back(bytes.size());
    bytes += frame(crafted_gt(0.1 * i, i == 3 ? 4 : 3).SerializeAsString());
  }
  const fs::path p = fresh("mid_gt_.osi");
  spit(p, bytes);
  Collected c;
  auto r = import_osi_trace(p.string(), {}, c.sink());
  ASSERT_TRUE(r) << r.message();
  EXPECT_TRUE(r->truncated);
  EXPECT_EQ(c.states.size(), 3u);
  EXPECT_EQ(r->fault_offset, offsets[3]);
  EXPECT_NE(r->fault.find("message 3"), std::string::npos) << r->fault;
}

TEST(OsiImportTest, EveryTornTailKeepsTheWholeMessagesBeforeIt) {
  const std::string whole = slurp(kNight);
  // Offsets of the messages, from the framing.
  std::vector<uint64_t> offsets;
  for (uint64_t o = 0; o < whole.size();) {
    offsets.push_back(o);
    const auto* b = reinterpret_cast<const unsigned char*>(whole.data() + o);
    o += 4 + (uint64_t(b[0]) | uint64_t(b[1]) << 8 | uint64_t(b[2]) << 16 | uint64_t(b[3]) << 24);
  }
  ASSERT_EQ(offsets.size(), 60u);
  const fs::path p = fresh("torn_sv_.osi");
  for (uint64_t cut : {offsets[59] + 1, offsets[59] + 3, offsets[59] + 10, uint64_t(whole.size() - 1), offsets[30] + 7}) {
    spit(p, whole.substr(0, cut));
    Collected c;
    auto r = import_osi_trace(p.string(), {}, c.sink());
    ASSERT_TRUE(r) << r.message();
    EXPECT_TRUE(r->truncated) << cut;
    const size_t whole_messages = static_cast<size_t>(std::upper_bound(offsets.begin(), offsets.end(), cut) - offsets.begin()) - 1;
    EXPECT_EQ(c.states.size(), whole_messages) << cut;
    EXPECT_EQ(r->fault_offset, offsets[whole_messages]) << cut;
  }
}

TEST(OsiImportTest, ForeignFilesAndBadMessagesAreRefusedWithAReason) {
  const fs::path p = fresh("foreign_gt_.osi");
  spit(p, std::string("\xff\xff\xff\xff" "garbage", 11));
  auto r = import_osi_trace(p.string(), {}, [](double, const v1::FrameState&) -> Result<void> { return {}; });
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("not an OSI trace"), std::string::npos) << r.message();

  spit(p, "");
  EXPECT_FALSE(import_osi_trace(p.string(), {}, [](double, const v1::FrameState&) -> Result<void> { return {}; }));

  // Time going back, and a host that is not there.
  std::string bytes = frame(crafted_gt(1.0).SerializeAsString()) + frame(crafted_gt(0.5).SerializeAsString());
  spit(p, bytes);
  Collected c;
  auto back = import_osi_trace(p.string(), {}, c.sink());
  ASSERT_TRUE(back);
  EXPECT_TRUE(back->truncated);
  EXPECT_NE(back->fault.find("back in time"), std::string::npos) << back->fault;

  auto gt = crafted_gt(0.0);
  gt.mutable_host_vehicle_id()->set_value(99);
  spit(p, frame(gt.SerializeAsString()));
  auto nohost = import_osi_trace(p.string(), {}, c.sink());
  ASSERT_FALSE(nohost);
  EXPECT_NE(nohost.message().find("99"), std::string::npos) << nohost.message();

  // A position roadlux refuses (beyond 1e7 m) is named with the message.
  gt = crafted_gt(0.0);
  gt.mutable_moving_object(0)->mutable_base()->mutable_position()->set_x(1e9);
  spit(p, frame(gt.SerializeAsString()));
  auto far = import_osi_trace(p.string(), {}, c.sink());
  ASSERT_FALSE(far);
  EXPECT_NE(far.message().find("message 0"), std::string::npos) << far.message();
}

// ---- esmini ----------------------------------------------------------------------------

namespace {

const char* const kEsminiFields[] = {"Entity_Name [-]", "Entity_ID [-]", "Current_Speed [m/s]", "Wheel_Angle [deg]",
                                     "Wheel_Rotation [-]", "bb_x [m]", "bb_y [m]", "bb_z [m]", "bb_length [m]",
                                     "bb_width [m]", "bb_height [m]", "World_Position_X [m]", "World_Position_Y [m]",
                                     "World_Position_Z [m]", "Vel_X [m/s]", "Vel_Y [m/s]", "Vel_Z [m/s]", "Acc_X [m/s2]",
                                     "Acc_Y [m/s2]", "Acc_Z [m/s2]", "Distance_Travelled_Along_Road_Segment [m]",
                                     "Lateral_Distance_Lanem [m]", "lane_id", "lane_offset [m]",
                                     "World_Heading_Angle [rad]", "Heading_Angle_Rate [rad/s]",
                                     "Relative_Heading_Angle [rad]", "Relative_Heading_Angle_Drive_Direction [rad]",
                                     "World_Pitch_Angle [rad]", "Road_Curvature [1/m]", "collision_ids"};

// A log as esmini's CSV_Logger::Open and LogVehicleData write it: the banner, the header with
// 31 columns per entity, rows of "value, " (older releases: "Entitity_").
std::string esmini_log(int rows, bool old_spelling = false) {
  std::string s =
      "esmini GIT REV: 1a2b3c\nesmini GIT TAG: v2.37.4\nesmini GIT BRANCH: master\nesmini BUILD VERSION: 2.37.4\n"
      "Scenario File Name: ../resources/xosc/cut-in.xosc\nNumber of Vehicles: 2\nIndex [-] , TimeStamp [s] , ";
  for (int k = 1; k <= 2; ++k) {
    for (const char* f : kEsminiFields) {
      std::string name = f;
      if (old_spelling && name.rfind("Entity_", 0) == 0) name = "Entitity_" + name.substr(7);
      if (k == 1 && name == "lane_offset [m]") name = "lane_offset[m]";  // #1's spelling, as esmini's
      s += "#" + std::to_string(k) + " " + name + " , ";
    }
  }
  s += "\n";
  for (int i = 0; i < rows; ++i) {
    const double t = 0.05 * i;
    char row[2048];
    std::snprintf(row, sizeof row,
                  "%d, %f, Ego, 0, 20.000000, 0.010000, 0.000000, 1.400000, 0.000000, 0.750000, 5.040000, 2.000000, "
                  "1.500000, %f, 4.500000, 0.100000, 20.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, %f, "
                  "0.000000, -1, 0.000000, 0.200000, 0.000000, 0.000000, 0.000000, -0.020000, 0.000000, , "
                  "Target, 1, 15.000000, 0.000000, 0.000000, 1.400000, 0.000000, 0.750000, 5.040000, 2.000000, "
                  "1.500000, %f, 1.500000, 0.000000, -15.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, "
                  "0.000000, 0.000000, 1, 0.000000, 6.283000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, , \n",
                  i, t, 10.0 + 20.0 * t, 20.0 * t, 300.0 - 15.0 * t);
    s += row;
  }
  return s;
}

}  // namespace

TEST(EsminiImportTest, EntitiesBecomeTheEgoAndTrafficWithTheirHeadingsAndPitch) {
  for (bool old_spelling : {false, true}) {
    const fs::path p = fresh("drive.csv");
    spit(p, esmini_log(40, old_spelling));
    Collected c;
    auto r = import_esmini_csv(p.string(), {}, c.sink());
    ASSERT_TRUE(r) << r.message();
    EXPECT_NE(r->source.find("v2.37.4"), std::string::npos) << r->source;
    EXPECT_FALSE(r->truncated);
    ASSERT_EQ(c.states.size(), 40u);
    const auto& s = c.states[20];
    EXPECT_NEAR(c.times[20], 1.0, 1e-9);
    // esmini's position is already the rear-axle centre on the road.
    EXPECT_NEAR(s.ego_pose().position().x(), 30.0, 1e-6);
    EXPECT_NEAR(s.ego_pose().position().y(), 4.5, 1e-6);
    EXPECT_NEAR(s.ego_pose().position().z(), 0.1, 1e-6);
    const auto ypr = protocol::ypr_from_quat(protocol::to_glm(s.ego_pose().orientation()));
    EXPECT_NEAR(ypr.yaw_rad, 0.2, 1e-6);
    EXPECT_NEAR(ypr.pitch_rad, -0.02, 1e-6);  // esmini and roadlux: positive nose down
    ASSERT_EQ(s.traffic_size(), 1);
    EXPECT_EQ(s.traffic(0).id(), 1u);
    EXPECT_TRUE(s.traffic(0).lamps_on());
    EXPECT_NEAR(s.traffic(0).pose().position().x(), 285.0, 1e-6);
    // A heading of 6.283 (esmini's [0, 2pi) just below 2pi) points along +x.
    const glm::dvec3 fwd = protocol::to_glm(s.traffic(0).pose().orientation()) * glm::dvec3(1, 0, 0);
    EXPECT_NEAR(fwd.x, 1.0, 1e-6);
  }
}

TEST(EsminiImportTest, TheEgoCanBeNamedAndLampsSwitchedOff) {
  const fs::path p = fresh("drive.csv");
  spit(p, esmini_log(3));
  Collected c;
  ImportOptions opt;
  opt.ego_name = "Target";
  opt.esmini_traffic_lamps_on = false;
  auto r = import_esmini_csv(p.string(), opt, c.sink());
  ASSERT_TRUE(r) << r.message();
  EXPECT_NEAR(c.states[2].ego_pose().position().x(), 300.0 - 15.0 * 0.1, 1e-6);
  EXPECT_EQ(c.states[2].traffic(0).id(), 0u);
  EXPECT_FALSE(c.states[2].traffic(0).lamps_on());
  opt.ego_name = "Nobody";
  auto none = import_esmini_csv(p.string(), opt, c.sink());
  ASSERT_FALSE(none);
  EXPECT_NE(none.message().find("\"Target\""), std::string::npos) << none.message();
}

TEST(EsminiImportTest, ABannerCountBeyondAnyIntIsANoteNotUndefinedBehaviour) {
  // Found by fuzz_esmini (10M runs): "Number of Vehicles: 1e58" was cast to int.
  for (const char* count : {"1e58", "-3", "nan", "99999999999999999999"}) {
    std::string log = esmini_log(2);
    const size_t at = log.find("Number of Vehicles: 2");
    ASSERT_NE(at, std::string::npos);
    log.replace(at, 21, std::string("Number of Vehicles: ") + count);
    const fs::path p = fresh("count.csv");
    spit(p, log);
    Collected c;
    auto r = import_esmini_csv(p.string(), ImportOptions{}, c.sink());
    ASSERT_TRUE(r) << count << ": " << r.message();
    EXPECT_EQ(c.states.size(), 2u) << count;
  }
}

TEST(EsminiImportTest, ATornLastLineOrABadValueKeepsTheRowsBeforeIt) {
  const std::string log = esmini_log(10);
  const fs::path p = fresh("drive.csv");
  spit(p, log.substr(0, log.size() - 40));  // the last row cut short, as by a killed esmini
  Collected c;
  auto r = import_esmini_csv(p.string(), {}, c.sink());
  ASSERT_TRUE(r) << r.message();
  EXPECT_TRUE(r->truncated);
  EXPECT_EQ(c.states.size(), 9u);
  EXPECT_NE(r->fault.find("line 17"), std::string::npos) << r->fault;  // 6 banner lines, the header, rows 8..17

  std::string bad = log;
  const size_t at = bad.find("4.500000", bad.find("\n5, "));
  bad.replace(at, 8, "4.5x0000");
  spit(p, bad);
  Collected c2;
  auto r2 = import_esmini_csv(p.string(), {}, c2.sink());
  ASSERT_TRUE(r2) << r2.message();
  EXPECT_EQ(c2.states.size(), 5u);
  EXPECT_NE(r2->fault.find("#1 World_Position_Y [m]"), std::string::npos) << r2->fault;
  EXPECT_NE(r2->fault.find("line 13"), std::string::npos) << r2->fault;
}

TEST(EsminiImportTest, FilesThatAreNotLogsAreRefused) {
  const fs::path p = fresh("notes.csv");
  spit(p, "a,b,c\n1,2,3\n");
  auto r = import_esmini_csv(p.string(), {}, [](double, const v1::FrameState&) -> Result<void> { return {}; });
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("no header row"), std::string::npos) << r.message();

  std::string log = esmini_log(2);
  const size_t h = log.find("#1 World_Heading_Angle [rad] , ");
  log.erase(h, std::string("#1 World_Heading_Angle [rad] , ").size());
  spit(p, log);
  auto nohead = import_esmini_csv(p.string(), {}, [](double, const v1::FrameState&) -> Result<void> { return {}; });
  ASSERT_FALSE(nohead);
  EXPECT_NE(nohead.message().find("World_Heading_Angle"), std::string::npos) << nohead.message();

  auto dat = import_esmini_csv("sim.dat", {}, [](double, const v1::FrameState&) -> Result<void> { return {}; });
  ASSERT_FALSE(dat);
  EXPECT_NE(dat.message().find("--csv_logger"), std::string::npos);
}
