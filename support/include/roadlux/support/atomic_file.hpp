#pragma once
// Files appear whole or not at all: written under a temporary name in the same folder (so the
// rename stays on one file system), flushed to disk, then renamed over the target. A failure
// or an early return removes the temporary; a crash leaves at most "NAME.tmpPID", never half of
// NAME, and the next writer of NAME removes such leftovers of processes no longer alive. This is
// the one temporary-name policy of the project: every file written goes through here.

#include <filesystem>
#include <string>
#include <string_view>

#include "roadlux/support/error.hpp"

namespace roadlux::support {

// Writes `bytes` to `path` atomically.
Result<void> write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

// For writers that take a file name (OpenImageIO, streaming writers): they write to
// temp_path(); commit() syncs and renames it into place. Without commit() the destructor
// removes the temporary. keep_extension puts the extension last ("a.tmp123.exr"), so that
// writers that pick the format from the name still see it.
class AtomicFile {
 public:
  enum class Extension { kAppendPid, kKeep };
  explicit AtomicFile(std::filesystem::path path, Extension ext = Extension::kAppendPid);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::filesystem::path& temp_path() const { return temp_; }
  const std::filesystem::path& path() const { return path_; }
  Result<void> commit();
  void discard();

 private:
  std::filesystem::path path_, temp_;
  bool done_ = false;
};

}  // namespace roadlux::support
