// roadlux::support: atomic writes, resource lookup, error text.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/error.hpp"
#include "roadlux/support/resources.hpp"

namespace fs = std::filesystem;
using namespace roadlux;

namespace {
fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
std::string read(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}
size_t entries(const fs::path& d) {
  return static_cast<size_t>(std::distance(fs::directory_iterator(d), fs::directory_iterator()));
}
}  // namespace

TEST(SupportTest, AtomicWriteReplacesWholeAndLeavesNoTemporary) {
  const fs::path d = fresh_dir("atomic");
  const fs::path p = d / "a.json";
  ASSERT_TRUE(support::write_file_atomically(p, "first"));
  ASSERT_TRUE(support::write_file_atomically(p, "second, longer"));
  EXPECT_EQ(read(p), "second, longer");
  EXPECT_EQ(entries(d), 1u);
}

TEST(SupportTest, FailedWriteNamesThePathAndKeepsTheOldFile) {
  const fs::path d = fresh_dir("atomic-fail");
  const auto r = support::write_file_atomically(d / "no" / "such" / "dir" / "x.txt", "x");
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("no/such/dir"), std::string::npos) << r.message();
  // A target that is a directory cannot be replaced: the rename fails, the temporary goes.
  fs::create_directories(d / "target");
  fs::create_directories(d / "target" / "inside");
  const auto r2 = support::write_file_atomically(d / "target", "x");
  EXPECT_FALSE(r2);
  EXPECT_TRUE(fs::is_directory(d / "target"));
  EXPECT_EQ(entries(d), 1u) << "a temporary was left behind";
}

TEST(SupportTest, AtomicFileKeepsTheExtensionAndDiscardsWithoutCommit) {
  const fs::path d = fresh_dir("atomic-ext");
  {
    support::AtomicFile f(d / "frame.exr", support::AtomicFile::Extension::kKeep);
    EXPECT_EQ(f.temp_path().extension(), ".exr");
    EXPECT_EQ(f.temp_path().parent_path(), d);
    std::ofstream(f.temp_path()) << "half";
  }  // no commit: removed
  EXPECT_EQ(entries(d), 0u);
  support::AtomicFile f(d / "frame.exr", support::AtomicFile::Extension::kKeep);
  std::ofstream(f.temp_path()) << "whole";
  ASSERT_TRUE(f.commit());
  EXPECT_EQ(read(d / "frame.exr"), "whole");
  EXPECT_EQ(entries(d), 1u);
}

TEST(SupportTest, ResourcesAreFoundBesideTheExecutableOrThroughTheOverride) {
  // The build copies every shipped resource into build/share/roadlux, beside bin/.
  auto table = support::find_resource("headlamps/unece_r112_class_b_passing_beam.json");
  ASSERT_TRUE(table) << table.message();
  EXPECT_TRUE(fs::is_regular_file(*table));
  const fs::path d = fresh_dir("share-override");
  fs::create_directories(d / "plots");
  std::ofstream(d / "plots" / "mine.py") << "print(1)\n";
  ::setenv("ROADLUX_DATA_DIR", d.c_str(), 1);
  auto mine = support::find_resource("plots/mine.py");
  ::unsetenv("ROADLUX_DATA_DIR");
  ASSERT_TRUE(mine) << mine.message();
  EXPECT_EQ(*mine, d / "plots" / "mine.py");
}

TEST(SupportTest, AMissingResourceNamesEveryPlaceLookedIn) {
  ::setenv("ROADLUX_DATA_DIR", "/nonexistent-roadlux-data", 1);
  auto r = support::find_resource("lamps/none.ies");
  ::unsetenv("ROADLUX_DATA_DIR");
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("/nonexistent-roadlux-data/lamps/none.ies"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("share/roadlux/lamps/none.ies"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("ROADLUX_DATA_DIR"), std::string::npos);
}

TEST(SupportTest, ErrorTextIsCapped) {
  const Error e = make_error(std::string(100000, 'x'));
  EXPECT_LE(e.message.size(), kMaxErrorChars + 16);
}
