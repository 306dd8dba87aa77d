#include "roadlux/support/atomic_file.hpp"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <signal.h>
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

// Temporaries of `path` that a killed writer left ("NAME.tmpPID", or "STEM.tmpPID.EXT" with
// Extension::kKeep) are removed when the next writer of NAME starts, if no process PID is alive.
void remove_stale_temporaries(const fs::path& path) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const std::string whole = path.filename().string() + ".tmp";
  const std::string stem = path.stem().string() + ".tmp", ext = path.extension().string();
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    std::string digits;
    if (name.starts_with(whole)) digits = name.substr(whole.size());
    else if (!ext.empty() && name.starts_with(stem) && name.ends_with(ext) && name.size() > stem.size() + ext.size())
      digits = name.substr(stem.size(), name.size() - stem.size() - ext.size());
    if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    if (pid == ::getpid() || pid <= 0 || ::kill(pid, 0) == 0 || errno != ESRCH) continue;  // alive, or not ours to judge
    std::error_code rm;
    fs::remove(it->path(), rm);
  }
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

AtomicFile::AtomicFile(fs::path path, Extension ext) : path_(std::move(path)), temp_(temporary_name(path_, ext)) {
  remove_stale_temporaries(path_);
}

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
