#pragma once
// Recordings of a drive (.rlxr, docs/formats.md): a header, then append-only records, each the
// bytes of one protocol envelope as received (states, and the control requests that change
// what is rendered) with its simulation time, a length and a CRC-32C. A record is one write(2)
// of the whole of it, so a recorder killed with SIGKILL loses at most the record it was
// writing; a reader finds such a torn or corrupt tail, says where (file, offset, record
// number) and keeps every record before it.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "roadlux/support/error.hpp"

namespace roadlux::scenarios {

inline constexpr uint32_t kRecordingVersion = 1;
inline constexpr uint32_t kMaxRecordingHeaderBytes = 1u << 16;  // 64 KiB of JSON
inline constexpr uint32_t kMaxRecordBytes = 64u << 20;          // the control channel's limit
inline constexpr uint64_t kMaxRecordingBytes = uint64_t(64) << 30;
inline constexpr uint64_t kMaxPayloadsInMemory = uint64_t(4) << 30;  // read with payloads kept

// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as iSCSI and ext4 use it.
uint32_t crc32c(const void* data, size_t size, uint32_t crc = 0);

struct RecordingHeader {
  std::string scene_name;        // the scene the drive ran on ("" when not known)
  std::string scene_hash;        // "crc32c:XXXXXXXX" of the scene file's bytes, or ""
  std::string protocol = "1.2";  // protocol version of the envelopes (major.minor)
  std::string created_utc;       // ISO 8601, filled in by the writer when empty
  std::string tool;              // what wrote it ("roadlux record", "roadlux scenario import ...")
};

struct Record {
  double sim_time_s = 0;
  uint64_t offset = 0;  // of the record's length field in the file
  std::string bytes;    // the envelope (empty when read without payloads)
};

struct RecordingScan {
  RecordingHeader header;
  std::vector<Record> records;  // every good record, in file order
  uint64_t good_bytes = 0;      // the file up to the end of the last good record
  uint64_t file_bytes = 0;
  // A tail that is not a whole, correct record: where it starts and why it was not taken.
  bool torn_tail = false;
  uint64_t tail_offset = 0;
  size_t tail_record = 0;  // its record number (0-based): records.size()
  std::string tail_problem;
};

// Appends records to a new file (never an existing one). Each append is one write(2); the
// file is fsynced at most once a second and on close, so a power cut loses at most the last
// second, and a killed process nothing but the record in flight.
class RecordingWriter {
 public:
  static Result<std::unique_ptr<RecordingWriter>> create(const std::string& path, RecordingHeader header);
  ~RecordingWriter();  // syncs and closes
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;
  Result<void> append(double sim_time_s, std::string_view envelope_bytes);
  Result<void> sync();
  uint64_t records() const { return records_; }
  uint64_t bytes() const { return bytes_; }
  const std::string& path() const { return path_; }

 private:
  RecordingWriter() = default;
  std::string path_;
  int fd_ = -1;
  uint64_t records_ = 0, bytes_ = 0;
  double last_sync_s_ = 0;
};

// The whole file in memory is not needed: with keep_payloads false only the offsets and times
// are kept. An error only when the file cannot be a recording at all (not a regular file, bad
// magic, unknown version, a damaged header); a damaged tail is reported in the scan instead.
Result<RecordingScan> read_recording(const std::string& path, bool keep_payloads = true);
// The same on bytes in memory (for tests and fuzzing); `source` names them in errors.
Result<RecordingScan> parse_recording(std::string_view bytes, const std::string& source, bool keep_payloads = true);
// Cuts a torn or corrupt tail off (truncates to good_bytes); returns what was cut, in bytes.
Result<uint64_t> repair_recording(const std::string& path);

}  // namespace roadlux::scenarios
