#include "roadlux/support/atomic_file.hpp"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>

namespace roadlux::support {
namespace fs = std::filesystem;

namespace {

std::filesystem::path temporary_name(const fs::path& path, AtomicFile::Extension ext) {
  const std::string pid = std::to_string(::getpid());
  if (ext == AtomicFile::Extension::kKeep && path.has_extension()) {
    fs::path t = path;
    t.replace_extension(fmt::format(".tmp{}{}", pid, path.extension().string()));
    return t;
  }
  return fs::path(path.string() + ".tmp" + pid);
}

// fsync of the file's data, so that the rename cannot reach the disk before the contents.
Result<void> sync_file(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return make_error(fmt::format("cannot open {} to sync it: {}", p.string(), std::strerror(errno)));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0 && err != EINVAL) return make_error(fmt::format("cannot sync {}: {}", p.string(), std::strerror(err)));
  return {};
}

Result<void> write_all(const fs::path& p, std::string_view bytes) {
  const int fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return make_error(fmt::format("cannot write {}: {}", p.string(), std::strerror(errno)));
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = errno;
      ::close(fd);
      return make_error(fmt::format("short write to {}: {}", p.string(), std::strerror(err)));
    }
    done += static_cast<size_t>(n);
  }
  if (::close(fd) != 0) return make_error(fmt::format("cannot close {}: {}", p.string(), std::strerror(errno)));
  return {};  // commit() syncs before the rename
}

}  // namespace

AtomicFile::AtomicFile(fs::path path, Extension ext) : path_(std::move(path)), temp_(temporary_name(path_, ext)) {}

AtomicFile::~AtomicFile() { discard(); }

void AtomicFile::discard() {
  if (done_) return;
  done_ = true;
  std::error_code ec;
  fs::remove(temp_, ec);
}

Result<void> AtomicFile::commit() {
  if (done_) return make_error(fmt::format("{}: already committed or discarded", path_.string()));
  if (auto s = sync_file(temp_); !s) {
    discard();
    return s;
  }
  std::error_code ec;
  fs::rename(temp_, path_, ec);
  if (ec) {
    discard();
    return make_error(fmt::format("cannot rename {} to {}: {}", temp_.string(), path_.string(), ec.message()));
  }
  done_ = true;
  return {};
}

Result<void> write_file_atomically(const fs::path& path, std::string_view bytes) {
  AtomicFile f(path);
  if (auto w = write_all(f.temp_path(), bytes); !w) return w;  // the destructor removes the temporary
  return f.commit();
}

}  // namespace roadlux::support
