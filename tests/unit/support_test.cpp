// roadlux::support: atomic writes, resource lookup, error text.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <chrono>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "roadlux/btf/btf_file.hpp"
#include "roadlux/headlamps/photometry_io.hpp"
#include "roadlux/scenarios/road_scene.hpp"
#include "roadlux/support/atomic_file.hpp"
#include "roadlux/support/read_file.hpp"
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

// A killed writer's temporaries go when the next writer of the same name starts; a live
// process's stay (its write may still be under way).
TEST(AtomicFileTest, NextWriterRemovesTheTemporariesOfDeadWriters) {
  const fs::path d = fresh_dir("roadlux-stale");
  // A PID that is certainly dead: a child that has exited and been reaped.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  const std::string dead = std::to_string(child), alive = std::to_string(::getppid());
  for (const std::string& name : {"frame.png.tmp" + dead, "frame.tmp" + dead + ".png", "frame.png.tmp" + alive, "other.png.tmp" + dead})
    std::ofstream(d / name) << "half";
  ASSERT_TRUE(support::write_file_atomically(d / "frame.png", "whole"));
  EXPECT_EQ(read(d / "frame.png"), "whole");
  EXPECT_FALSE(fs::exists(d / ("frame.png.tmp" + dead)));
  EXPECT_FALSE(fs::exists(d / ("frame.tmp" + dead + ".png")));
  EXPECT_TRUE(fs::exists(d / ("frame.png.tmp" + alive)));  // alive: not ours to remove
  EXPECT_TRUE(fs::exists(d / ("other.png.tmp" + dead)));   // another file's: its own writer cleans it
}

// Readers take regular files only: a FIFO would block open() or read() (a server's loop among
// them), a device or folder makes no sense; each is refused at once with what it is.
TEST(ReadFileTest, FifosDevicesAndFoldersAreRefusedWithoutBlocking) {
  const fs::path d = fresh_dir("roadlux-fifo");
  const fs::path fifo = d / "scene.json";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = support::read_regular_file(fifo.string(), 1 << 20, "scene file");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));  // would hang forever before
  ASSERT_FALSE(r);
  EXPECT_NE(r.message().find("a FIFO"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find(fifo.string()), std::string::npos) << r.message();
  auto dev = support::read_regular_file("/dev/zero", 1 << 20);
  ASSERT_FALSE(dev);
  EXPECT_NE(dev.message().find("a device"), std::string::npos) << dev.message();
  auto dir = support::open_regular_file(d.string());
  ASSERT_FALSE(dir);
  EXPECT_NE(dir.message().find("a folder"), std::string::npos) << dir.message();
  std::ofstream(d / "big") << std::string(2000, 'x');
  auto big = support::read_regular_file((d / "big").string(), 1000);
  ASSERT_FALSE(big);
  EXPECT_NE(big.message().find("2000 bytes"), std::string::npos) << big.message();
  auto ok = support::read_regular_file((d / "big").string(), 2000);
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->size(), 2000u);
  // The readers of the modules go through it.
  auto scene = roadlux::scenarios::load_scene_file(fifo.string());
  ASSERT_FALSE(scene);
  EXPECT_NE(scene.message().find("a FIFO"), std::string::npos) << scene.message();
  auto btf = roadlux::btf::BtfReader::open(fifo.string());
  ASSERT_FALSE(btf);
  EXPECT_NE(btf.message().find("a FIFO"), std::string::npos) << btf.message();
  auto lamp = roadlux::headlamps::load_photometry(fifo.string());
  ASSERT_FALSE(lamp);
  EXPECT_NE(lamp.message().find("a FIFO"), std::string::npos) << lamp.message();
}
