#pragma once
// Envelope encoding and decoding with size and version checks.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "roadlux/support/error.hpp"
#include "roadlux/v1/envelope.pb.h"

namespace roadlux::protocol {

inline constexpr uint32_t kProtocolVersion = 1;
// v1.1: optional clearness and dimming (an explicit 0 is honoured), azimuths wrapped, seq
// policy (>= 1, increasing), reset_sequence, the rejection ring in stats.
inline constexpr uint32_t kProtocolMinor = 3;

// Default application limits on one message. The server sets ZMQ_MAXMSGSIZE of each socket to
// its limit, so ZeroMQ drops a larger message (and the connection it came on) before
// buffering it: 250 MiB requests no longer cost 250 MiB each.
inline constexpr size_t kMaxStateMessageBytes = 1u << 20;     // 1 MiB: a state is a few KB
inline constexpr size_t kMaxControlMessageBytes = 64u << 20;  // 64 MiB: photometry uploads
// What a client accepts in a reply (an EXR capture at 4K is ~100 MB).
inline constexpr int64_t kTransportMaxMessageBytes = 256ll << 20;


// Parses one message. Rejects: more than max_bytes, bytes that are not a valid Envelope,
// a protocol_version other than kProtocolVersion, an envelope without a body.
Result<v1::Envelope> decode(std::span<const std::byte> bytes, size_t max_bytes);
Result<v1::Envelope> decode(const void* data, size_t size, size_t max_bytes);

std::string encode(const v1::Envelope& envelope);

// libprotobuf writes a line to stderr for some malformed messages (a string field that is not
// UTF-8), past the server's rate-limited log: a flood of such messages would flood stderr.
// decode() already says why a message was refused, so the server discards those lines.
void silence_protobuf_log();

// An envelope with the current version, seq and sim time filled in.
v1::Envelope make_envelope(uint64_t seq, double sim_time_s = 0.0);

}  // namespace roadlux::protocol
