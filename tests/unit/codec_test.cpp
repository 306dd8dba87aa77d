#include <gtest/gtest.h>

#include <random>

#include "roadlux/protocol/codec.hpp"
#include "roadlux/protocol/pose.hpp"

namespace pr = roadlux::protocol;
using roadlux::v1::Envelope;

namespace {
Envelope sample_state(uint64_t seq) {
  Envelope e = pr::make_envelope(seq, 12.5);
  pr::set_pose({1.0, 2.0, 3.0}, {0.3, 0.01, -0.02}, e.mutable_state()->mutable_ego_pose());
  e.mutable_state()->mutable_weather()->set_fog_visibility_m(150.0);
  auto* lamp = e.mutable_state()->add_headlamps();
  lamp->set_id(1);
  lamp->set_on(true);
  return e;
}
}  // namespace

TEST(CodecTest, RoundTripKeepsEveryField) {
  const Envelope in = sample_state(77);
  const std::string bytes = pr::encode(in);
  const auto d = pr::decode(bytes.data(), bytes.size(), pr::kMaxStateMessageBytes);
  ASSERT_TRUE(d) << d.message();
  EXPECT_EQ(d->seq(), 77u);
  EXPECT_EQ(d->sim_time_s(), 12.5);
  EXPECT_EQ(d->state().ego_pose().position().y(), 2.0);
  ASSERT_TRUE(d->state().weather().has_fog_visibility_m());
  EXPECT_EQ(d->state().weather().fog_visibility_m(), 150.0);
  EXPECT_EQ(d->state().headlamps(0).id(), 1u);
  EXPECT_EQ(d->SerializeAsString(), bytes);
}

TEST(CodecTest, AbsentFogMeansUnlimitedVisibility) {
  Envelope in = sample_state(1);
  in.mutable_state()->mutable_weather()->clear_fog_visibility_m();
  const std::string bytes = pr::encode(in);
  const auto d = pr::decode(bytes.data(), bytes.size(), pr::kMaxStateMessageBytes);
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->state().weather().has_fog_visibility_m());
}

TEST(CodecTest, RejectsWrongVersionAndSaysBoth) {
  Envelope in = sample_state(1);
  in.set_protocol_version(2);
  const std::string bytes = pr::encode(in);
  const auto d = pr::decode(bytes.data(), bytes.size(), pr::kMaxStateMessageBytes);
  EXPECT_FALSE(d);
  EXPECT_NE(d.message().find("protocol_version is 2"), std::string::npos) << d.message();
  EXPECT_NE(d.message().find("speaks 1"), std::string::npos) << d.message();
}

TEST(CodecTest, RejectsOversizedBeforeParsing) {
  const std::string big(2000, 'x');
  const auto d = pr::decode(big.data(), big.size(), 1000);
  EXPECT_FALSE(d);
  EXPECT_NE(d.message().find("2000 bytes exceeds the limit of 1000"), std::string::npos) << d.message();
}

TEST(CodecTest, RejectsEveryTruncationOfAValidMessage) {
  const std::string bytes = pr::encode(sample_state(5));
  int accepted = 0;
  for (size_t n = 0; n < bytes.size(); ++n) {
    const auto d = pr::decode(bytes.data(), n, pr::kMaxStateMessageBytes);
    // A prefix may happen to be a complete, valid envelope only if it still has version and body.
    if (d) {
      ++accepted;
      EXPECT_EQ(d->protocol_version(), pr::kProtocolVersion);
      EXPECT_NE(d->body_case(), Envelope::BODY_NOT_SET);
    } else {
      EXPECT_FALSE(d.message().empty());
    }
  }
  EXPECT_LT(accepted, 3);  // the body is the last field: almost every cut loses it or breaks it
}

TEST(CodecTest, RandomBytesNeverCrashAndAreAlmostAlwaysRejected) {
  std::mt19937 rng(1234);
  int accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    std::string junk(rng() % 300, '\0');
    for (auto& c : junk) c = static_cast<char>(rng());
    const auto d = pr::decode(junk.data(), junk.size(), pr::kMaxStateMessageBytes);
    if (d) ++accepted;
    else EXPECT_FALSE(d.message().empty());
  }
  // Junk passes the codec only if it parses as protobuf with version 1 and a body; the validator
  // then still judges the content.
  EXPECT_LT(accepted, 20);
}

TEST(CodecTest, EmptyMessageAndMissingBodyAreRejected) {
  EXPECT_FALSE(pr::decode("", 0, 100));
  const std::string no_body = pr::encode(pr::make_envelope(3));
  const auto d = pr::decode(no_body.data(), no_body.size(), 100);
  EXPECT_FALSE(d);
  EXPECT_NE(d.message().find("no body"), std::string::npos);
}
