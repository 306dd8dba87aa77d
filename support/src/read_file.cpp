#include "roadlux/support/read_file.hpp"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

namespace roadlux::support {
namespace {

const char* kind_of(mode_t m) {
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m) || S_ISBLK(m)) return "a device";
  if (S_ISDIR(m)) return "a folder";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

// An fd on a regular file (blocking again once that is known), its size in *bytes.
Result<int> open_checked(const std::string& path, const char* what, uint64_t* bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return make_error(fmt::format("{}: cannot open the {}: {}", path, what, std::strerror(errno)));
  struct stat st{};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const mode_t m = st.st_mode;
    ::close(fd);
    return make_error(fmt::format("{}: the {} is {}; only regular files are read", path, what, kind_of(m)));
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  *bytes = static_cast<uint64_t>(st.st_size);
  return fd;
}

}  // namespace

Result<std::string> read_regular_file(const std::string& path, uint64_t max_bytes, const char* what) {
  uint64_t size = 0;
  auto fd = open_checked(path, what, &size);
  if (!fd) return fd.error();
  if (size > max_bytes) {
    ::close(*fd);
    return make_error(fmt::format("{}: the {} is {} bytes, more than the {} accepted", path, what, size, max_bytes));
  }
  std::string out(static_cast<size_t>(size), '\0');
  size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::read(*fd, out.data() + done, out.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(*fd);
      return make_error(fmt::format("{}: cannot read the {}: {}", path, what, std::strerror(err)));
    }
    if (n == 0) break;  // shrank meanwhile: what is there
    done += static_cast<size_t>(n);
  }
  out.resize(done);
  ::close(*fd);
  return out;
}

Result<uint64_t> regular_file_size(const std::string& path, const char* what) {
  uint64_t size = 0;
  auto fd = open_checked(path, what, &size);
  if (!fd) return fd.error();
  ::close(*fd);
  return size;
}

Result<std::FILE*> open_regular_file(const std::string& path, const char* what) {
  uint64_t size = 0;
  auto fd = open_checked(path, what, &size);
  if (!fd) return fd.error();
  std::FILE* f = ::fdopen(*fd, "rb");
  if (!f) {
    ::close(*fd);
    return make_error(fmt::format("{}: cannot open the {}: {}", path, what, std::strerror(errno)));
  }
  return f;
}

}  // namespace roadlux::support
