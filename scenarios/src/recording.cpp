#include "roadlux/scenarios/recording.hpp"

#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <functional>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "roadlux/support/read_file.hpp"

namespace roadlux::scenarios {

namespace {

constexpr char kMagic[8] = {'R', 'L', 'X', 'R', 'E', 'C', '\r', '\n'};
constexpr size_t kRecordHead = 16;  // u32 length, u32 crc, f64 sim_time

constexpr std::array<uint32_t, 256> make_crc32c_table() {
  std::array<uint32_t, 256> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<uint32_t, 256> kCrc32cTable = make_crc32c_table();

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string utc_now_iso8601() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void put_u32(std::string& out, uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); }

// Reads up to `size` bytes at `offset` into `out`; returns how many it got.
using ReadAt = std::function<size_t(uint64_t offset, size_t size, char* out)>;

Result<RecordingScan> scan(const ReadAt& read_at, uint64_t file_bytes, const std::string& source, bool keep_payloads) {
  RecordingScan s;
  s.file_bytes = file_bytes;
  char head[16];
  if (read_at(0, 16, head) < 16 || std::memcmp(head, kMagic, 8) != 0)
    return make_error(fmt::format("{}: not a roadlux recording (no RLXREC magic at offset 0)", source));
  uint32_t version = 0, n = 0;
  std::memcpy(&version, head + 8, 4);
  std::memcpy(&n, head + 12, 4);
  if (version != kRecordingVersion)
    return make_error(fmt::format("{}: recording version {}, this roadlux reads version {}", source, version, kRecordingVersion));
  if (n > kMaxRecordingHeaderBytes || 16 + uint64_t(n) + 4 > file_bytes)
    return make_error(fmt::format("{}: header of {} bytes at offset 16 does not fit (at most {} bytes, file of {})", source, n,
                                  kMaxRecordingHeaderBytes, file_bytes));
  std::string text(n, '\0');
  uint32_t crc = 0;
  if (read_at(16, n, text.data()) < n || read_at(16 + n, 4, reinterpret_cast<char*>(&crc)) < 4)
    return make_error(fmt::format("{}: truncated header", source));
  if (crc32c(text.data(), text.size()) != crc)
    return make_error(fmt::format("{}: the header (offset 16, {} bytes) fails its CRC-32C", source, n));
  try {
    const auto j = nlohmann::json::parse(text);
    if (!j.is_object() || j.value("format", "") != "roadlux-recording")
      return make_error(fmt::format("{}: header: \"format\" must be \"roadlux-recording\"", source));
    s.header.scene_name = j.value("scene", "");
    s.header.scene_hash = j.value("scene_hash", "");
    s.header.protocol = j.value("protocol", "");
    s.header.created_utc = j.value("created_utc", "");
    s.header.tool = j.value("tool", "");
  } catch (const nlohmann::json::exception& e) {
    return make_error(fmt::format("{}: header: {}", source, e.what()));
  }
  uint64_t at = 16 + uint64_t(n) + 4;
  s.good_bytes = at;
  std::string payload;
  uint64_t kept = 0;
  while (at < file_bytes) {
    auto tail = [&](std::string why) {
      s.torn_tail = true;
      s.tail_offset = at;
      s.tail_record = s.records.size();
      s.tail_problem = std::move(why);
    };
    char rh[kRecordHead];
    if (file_bytes - at < kRecordHead) {
      tail(fmt::format("{} bytes, less than a record head (16)", file_bytes - at));
      break;
    }
    if (read_at(at, kRecordHead, rh) < kRecordHead) {
      tail("cannot read the record head");
      break;
    }
    uint32_t len = 0, rcrc = 0;
    double t = 0;
    std::memcpy(&len, rh, 4);
    std::memcpy(&rcrc, rh + 4, 4);
    std::memcpy(&t, rh + 8, 8);
    if (len > kMaxRecordBytes) {
      tail(fmt::format("length {} exceeds the largest record ({} bytes)", len, kMaxRecordBytes));
      break;
    }
    if (file_bytes - at - kRecordHead < len) {
      tail(fmt::format("torn: {} of its {} bytes are there", file_bytes - at - kRecordHead, len));
      break;
    }
    payload.resize(len);
    if (read_at(at + kRecordHead, len, payload.data()) < len) {
      tail("cannot read the record");
      break;
    }
    if (crc32c(payload.data(), len, crc32c(rh + 8, 8)) != rcrc) {
      tail("fails its CRC-32C");
      break;
    }
    if (!std::isfinite(t)) {
      tail(fmt::format("sim_time {} is not finite", t));
      break;
    }
    if (keep_payloads && (kept += len) > kMaxPayloadsInMemory)
      return make_error(fmt::format("{}: more than {} GiB of records to hold in memory (record {} at offset {})", source,
                                    kMaxPayloadsInMemory >> 30, s.records.size(), at));
    Record r;
    r.sim_time_s = t;
    r.offset = at;
    if (keep_payloads) r.bytes = payload;
    s.records.push_back(std::move(r));
    at += kRecordHead + len;
    s.good_bytes = at;
  }
  return s;
}

}  // namespace

uint32_t crc32c(const void* data, size_t size, uint32_t crc) {
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = kCrc32cTable[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

Result<std::unique_ptr<RecordingWriter>> RecordingWriter::create(const std::string& path, RecordingHeader header) {
  if (header.created_utc.empty()) header.created_utc = utc_now_iso8601();
  const nlohmann::json j = {{"format", "roadlux-recording"}, {"scene", header.scene_name}, {"scene_hash", header.scene_hash},
                            {"protocol", header.protocol}, {"created_utc", header.created_utc}, {"tool", header.tool}};
  const std::string text = j.dump();
  if (text.size() > kMaxRecordingHeaderBytes) return make_error(fmt::format("{}: header too large ({} bytes)", path, text.size()));
  std::unique_ptr<RecordingWriter> w(new RecordingWriter());
  w->path_ = path;
  // A new file only: a recording is appended to live, so there is no temporary to rename;
  // never replacing a file keeps an earlier drive safe.
  w->fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0644);
  if (w->fd_ < 0)
    return make_error(fmt::format("{}: cannot create it: {}{}", path, std::strerror(errno),
                                  errno == EEXIST ? " (a recording is never overwritten; remove it or choose another name)" : ""));
  std::string head(kMagic, 8);
  put_u32(head, kRecordingVersion);
  put_u32(head, static_cast<uint32_t>(text.size()));
  head += text;
  put_u32(head, crc32c(text.data(), text.size()));
  if (::write(w->fd_, head.data(), head.size()) != static_cast<ssize_t>(head.size()) || ::fsync(w->fd_) != 0) {
    const int err = errno;
    ::close(w->fd_);
    w->fd_ = -1;
    ::unlink(path.c_str());
    return make_error(fmt::format("{}: cannot write the header: {}", path, std::strerror(err)));
  }
  w->bytes_ = head.size();
  w->last_sync_s_ = now_s();
  return w;
}

RecordingWriter::~RecordingWriter() {
  if (fd_ >= 0) {
    ::fsync(fd_);
    ::close(fd_);
  }
}

Result<void> RecordingWriter::append(double sim_time_s, std::string_view envelope_bytes) {
  if (envelope_bytes.size() > kMaxRecordBytes)
    return make_error(fmt::format("{}: a record of {} bytes exceeds {}", path_, envelope_bytes.size(), kMaxRecordBytes));
  if (!std::isfinite(sim_time_s)) return make_error(fmt::format("{}: sim_time {} is not finite", path_, sim_time_s));
  std::string rec;
  rec.reserve(kRecordHead + envelope_bytes.size());
  put_u32(rec, static_cast<uint32_t>(envelope_bytes.size()));
  char t[8];
  std::memcpy(t, &sim_time_s, 8);
  put_u32(rec, crc32c(envelope_bytes.data(), envelope_bytes.size(), crc32c(t, 8)));
  rec.append(t, 8);
  rec.append(envelope_bytes);
  // One write of the whole record (O_APPEND): a kill leaves it whole or torn, never interleaved.
  size_t done = 0;
  while (done < rec.size()) {
    const ssize_t n = ::write(fd_, rec.data() + done, rec.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return make_error(fmt::format("{}: write failed after {} records: {}", path_, records_, std::strerror(errno)));
    done += static_cast<size_t>(n);
  }
  ++records_;
  bytes_ += rec.size();
  if (now_s() - last_sync_s_ >= 1.0) return sync();
  return {};
}

Result<void> RecordingWriter::sync() {
  last_sync_s_ = now_s();
  if (::fsync(fd_) != 0) return make_error(fmt::format("{}: fsync failed: {}", path_, std::strerror(errno)));
  return {};
}

Result<RecordingScan> parse_recording(std::string_view bytes, const std::string& source, bool keep_payloads) {
  const ReadAt read_at = [&](uint64_t off, size_t size, char* out) -> size_t {
    if (off >= bytes.size()) return 0;
    const size_t n = std::min<uint64_t>(size, bytes.size() - off);
    std::memcpy(out, bytes.data() + off, n);
    return n;
  };
  return scan(read_at, bytes.size(), source, keep_payloads);
}

Result<RecordingScan> read_recording(const std::string& path, bool keep_payloads) {
  auto f = support::open_regular_file(path, "recording");
  if (!f) return f.error();
  const int fd = ::fileno(*f);
  struct stat st{};
  ::fstat(fd, &st);
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  if (size > kMaxRecordingBytes) {
    std::fclose(*f);
    return make_error(fmt::format("{}: {} bytes, more than the {} a recording may have", path, size, kMaxRecordingBytes));
  }
  const ReadAt read_at = [fd](uint64_t off, size_t n, char* out) -> size_t {
    size_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(fd, out + done, n - done, static_cast<off_t>(off + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) break;
      done += static_cast<size_t>(r);
    }
    return done;
  };
  auto s = scan(read_at, size, path, keep_payloads);
  std::fclose(*f);
  return s;
}

Result<uint64_t> repair_recording(const std::string& path) {
  auto s = read_recording(path, false);
  if (!s) return s.error();
  if (!s->torn_tail) return uint64_t{0};
  if (::truncate(path.c_str(), static_cast<off_t>(s->good_bytes)) != 0)
    return make_error(fmt::format("{}: cannot truncate it to {} bytes: {}", path, s->good_bytes, std::strerror(errno)));
  return s->file_bytes - s->good_bytes;
}

}  // namespace roadlux::scenarios
