#include "roadlux/protocol/codec.hpp"

#include <google/protobuf/stubs/logging.h>

#include <fmt/format.h>

namespace roadlux::protocol {

Result<v1::Envelope> decode(const void* data, size_t size, size_t max_bytes) {
  if (size > max_bytes) {
    return make_error(fmt::format("message of {} bytes exceeds the limit of {} bytes", size, max_bytes));
  }
  if (size == 0) {
    return make_error("empty message");
  }
  v1::Envelope env;
  if (!env.ParseFromArray(data, static_cast<int>(size))) {
    return make_error(fmt::format("{} bytes are not a valid roadlux.v1.Envelope (truncated or not protobuf)", size));
  }
  if (env.protocol_version() != kProtocolVersion) {
    return make_error(fmt::format("protocol_version is {}, this server speaks {}", env.protocol_version(),
                            kProtocolVersion));
  }
  if (env.body_case() == v1::Envelope::BODY_NOT_SET) {
    return make_error("envelope has no body (state, request or reply)");
  }
  return env;
}

Result<v1::Envelope> decode(std::span<const std::byte> bytes, size_t max_bytes) {
  return decode(bytes.data(), bytes.size(), max_bytes);
}

std::string encode(const v1::Envelope& envelope) { return envelope.SerializeAsString(); }

void silence_protobuf_log() {
  google::protobuf::SetLogHandler([](google::protobuf::LogLevel, const char*, int, const std::string&) {});
}

v1::Envelope make_envelope(uint64_t seq, double sim_time_s) {
  v1::Envelope env;
  env.set_protocol_version(kProtocolVersion);
  env.set_protocol_minor(kProtocolMinor);
  env.set_seq(seq);
  env.set_sim_time_s(sim_time_s);
  return env;
}

}  // namespace roadlux::protocol
