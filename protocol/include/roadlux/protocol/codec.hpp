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

// Default application limits on one message (the transport limit, ZMQ_MAXMSGSIZE, sits above
// these so that an oversized message is still seen, counted and answered).
inline constexpr size_t kMaxStateMessageBytes = 1u << 20;     // 1 MiB: a state is a few KB
inline constexpr size_t kMaxControlMessageBytes = 64u << 20;  // 64 MiB: photometry uploads
inline constexpr int64_t kTransportMaxMessageBytes = 256ll << 20;


// Parses one message. Rejects: more than max_bytes, bytes that are not a valid Envelope,
// a protocol_version other than kProtocolVersion, an envelope without a body.
Result<v1::Envelope> decode(std::span<const std::byte> bytes, size_t max_bytes);
Result<v1::Envelope> decode(const void* data, size_t size, size_t max_bytes);

std::string encode(const v1::Envelope& envelope);

// An envelope with the current version, seq and sim time filled in.
v1::Envelope make_envelope(uint64_t seq, double sim_time_s = 0.0);

}  // namespace roadlux::protocol
