// .rlxr recordings: CRC-32C, round trip, torn and corrupt tails found and kept apart, repair,
// and a writer killed with SIGKILL in the middle of a stream.

#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include "roadlux/scenarios/recording.hpp"

namespace fs = std::filesystem;
using namespace roadlux::scenarios;

namespace {
fs::path fresh(const std::string& name) {
  const fs::path p = fs::path(::testing::TempDir()) / name;
  fs::remove(p);
  return p;
}
std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}
std::string payload(int i) { return std::string(static_cast<size_t>(10 + i * 7), static_cast<char>('a' + i % 26)); }

fs::path write_three(const std::string& name) {
  const fs::path p = fresh(name);
  RecordingHeader h;
  h.scene_name = "country-road";
  h.scene_hash = "crc32c:01234567";
  h.tool = "recording_test";
  auto w = RecordingWriter::create(p.string(), h);
  EXPECT_TRUE(w) << w.message();
  for (int i = 0; i < 3; ++i) EXPECT_TRUE((*w)->append(0.5 * i, payload(i)));
  return p;
}
}  // namespace

TEST(RecordingTest, Crc32cKnownAnswer) {
  EXPECT_EQ(crc32c("123456789", 9), 0xE3069283u);  // the check value of CRC-32C
  EXPECT_EQ(crc32c("", 0), 0u);
  EXPECT_EQ(crc32c("6789", 4, crc32c("12345", 5)), 0xE3069283u);  // it chains
}

TEST(RecordingTest, RecordsComeBackWithTheirTimesAndTheHeader) {
  const fs::path p = write_three("three.rlxr");
  auto s = read_recording(p.string());
  ASSERT_TRUE(s) << s.message();
  EXPECT_FALSE(s->torn_tail) << s->tail_problem;
  ASSERT_EQ(s->records.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(s->records[i].bytes, payload(i));
    EXPECT_DOUBLE_EQ(s->records[i].sim_time_s, 0.5 * i);
  }
  EXPECT_EQ(s->header.scene_name, "country-road");
  EXPECT_EQ(s->header.scene_hash, "crc32c:01234567");
  EXPECT_EQ(s->header.protocol, "1.2");
  EXPECT_FALSE(s->header.created_utc.empty());
  EXPECT_EQ(s->good_bytes, s->file_bytes);
  // Never over an existing recording.
  auto again = RecordingWriter::create(p.string(), {});
  ASSERT_FALSE(again);
  EXPECT_NE(again.message().find("never overwritten"), std::string::npos) << again.message();
}

// Cut anywhere inside the last record: the first two stay, the tail is reported at the last
// record's offset; cut inside the header: the file is refused with a reason.
TEST(RecordingTest, EveryTruncationKeepsTheWholeRecordsBeforeIt) {
  const fs::path p = write_three("cut.rlxr");
  const std::string whole = slurp(p);
  auto full = parse_recording(whole, "cut.rlxr");
  ASSERT_TRUE(full);
  const uint64_t last = full->records[2].offset, second = full->records[1].offset;
  for (size_t n = 0; n < whole.size(); ++n) {
    auto s = parse_recording(std::string_view(whole).substr(0, n), "cut.rlxr");
    if (n < full->records[0].offset) {  // inside the file header
      EXPECT_FALSE(s) << n;
      continue;
    }
    ASSERT_TRUE(s) << n << ": " << s.message();
    const size_t expected = n >= whole.size() ? 3 : n >= last ? 2 : n >= second ? 1 : 0;
    EXPECT_EQ(s->records.size(), expected) << n;
    const bool at_boundary = n == full->records[0].offset || n == second || n == last;
    EXPECT_EQ(s->torn_tail, !at_boundary) << n;
    if (s->torn_tail) {
      EXPECT_EQ(s->tail_record, expected);
      EXPECT_EQ(s->tail_offset, full->records[expected].offset);
    }
  }
}

TEST(RecordingTest, ACorruptRecordEndsTheGoodPartAndRepairCutsIt) {
  const fs::path p = write_three("corrupt.rlxr");
  auto s0 = read_recording(p.string());
  ASSERT_TRUE(s0);
  std::string bytes = slurp(p);
  bytes[s0->records[1].offset + 20] ^= 0x40;  // a payload byte of record 1
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
  auto s = read_recording(p.string());
  ASSERT_TRUE(s);
  EXPECT_TRUE(s->torn_tail);
  EXPECT_EQ(s->records.size(), 1u);
  EXPECT_EQ(s->tail_record, 1u);
  EXPECT_EQ(s->tail_offset, s0->records[1].offset);
  EXPECT_NE(s->tail_problem.find("CRC-32C"), std::string::npos) << s->tail_problem;
  auto cut = repair_recording(p.string());
  ASSERT_TRUE(cut) << cut.message();
  EXPECT_EQ(*cut, s0->file_bytes - s0->records[1].offset);
  auto after = read_recording(p.string());
  ASSERT_TRUE(after);
  EXPECT_FALSE(after->torn_tail);
  EXPECT_EQ(after->records.size(), 1u);
  EXPECT_EQ(after->records[0].bytes, payload(0));
}

TEST(RecordingTest, ForeignAndDamagedFilesAreRefusedWithAReason) {
  auto foreign = parse_recording("PK\x03\x04 a zip file, not a recording", "x.rlxr");
  ASSERT_FALSE(foreign);
  EXPECT_NE(foreign.message().find("not a roadlux recording"), std::string::npos);
  const fs::path p = write_three("header.rlxr");
  std::string bytes = slurp(p);
  bytes[20] ^= 1;  // inside the header JSON
  auto bad = parse_recording(bytes, "header.rlxr");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.message().find("header"), std::string::npos) << bad.message();
  bytes = slurp(p);
  bytes[8] = 9;  // version
  auto v = parse_recording(bytes, "header.rlxr");
  ASSERT_FALSE(v);
  EXPECT_NE(v.message().find("version 9"), std::string::npos) << v.message();
  // A length field of 4 GiB - 1 is a bad tail, not an allocation.
  bytes = slurp(p);
  auto s = parse_recording(bytes, "len.rlxr");
  ASSERT_TRUE(s);
  const uint64_t at = s->records[2].offset;
  bytes[at] = bytes[at + 1] = bytes[at + 2] = bytes[at + 3] = '\xff';
  auto big = parse_recording(bytes, "len.rlxr");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->records.size(), 2u);
  EXPECT_NE(big->tail_problem.find("exceeds"), std::string::npos) << big->tail_problem;
}

// A recorder killed with SIGKILL while it appends: every record in the file but at most the
// last one is whole and correct, in order.
TEST(RecordingTest, SigkillLosesAtMostTheRecordBeingWritten) {
  const fs::path p = fresh("killed.rlxr");
  const pid_t child = ::fork();
  if (child == 0) {
    auto w = RecordingWriter::create(p.string(), {});
    if (!w) ::_exit(1);
    for (int i = 0;; ++i) (void)(*w)->append(i, std::string(static_cast<size_t>(100 + (i * 7919) % 60000), static_cast<char>(i)));
  }
  ::usleep(300000);
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  auto s = read_recording(p.string(), true);
  ASSERT_TRUE(s) << s.message();
  ASSERT_GT(s->records.size(), 10u);
  for (size_t i = 0; i < s->records.size(); ++i) {
    ASSERT_DOUBLE_EQ(s->records[i].sim_time_s, static_cast<double>(i));
    ASSERT_EQ(s->records[i].bytes.size(), static_cast<size_t>(100 + (static_cast<int>(i) * 7919) % 60000));
  }
  if (s->torn_tail) {
    EXPECT_EQ(s->tail_record, s->records.size());  // only the record in flight
  }
}
