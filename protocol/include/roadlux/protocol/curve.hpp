#pragma once
// ZeroMQ CURVE (CurveZMQ: Curve25519 keys, libsodium inside libzmq) for both sockets, with a
// ZAP handler (ZeroMQ RFC 27) that admits only the client public keys found in a folder.
//
// Key files are text, one `name = "Z85"` per line (Z85: 40 characters for 32 bytes):
//   NAME.key   public-key and secret-key, mode 0600; keep it private
//   NAME.pub   public-key only; what the other side needs
// Lines starting with '#' and blank lines are ignored.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include <zmq.hpp>

#include "roadlux/support/error.hpp"

namespace roadlux::protocol {

struct CurveKeyPair {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;  // Z85, 40 characters; empty in a .pub file
};

// A fresh key pair from libsodium's random source.
Result<CurveKeyPair> generate_curve_key_pair();
// Writes NAME.key (0600) and NAME.pub beside it; refuses to overwrite either.
Result<void> write_curve_key_files(const std::filesystem::path& name, const CurveKeyPair& keys);
// Reads a .key or .pub file; a .key must hold both keys, and they must belong together.
// Every error names the file and the line.
Result<CurveKeyPair> read_curve_key_file(const std::filesystem::path& path, bool need_secret);
// Every NAME.pub in `dir` (not recursive), by Z85 public key -> NAME. A file that does not
// parse is an error (a typo must not silently lock a client out); an empty folder is too.
Result<std::map<std::string, std::string>> read_curve_client_keys(const std::filesystem::path& dir);

// The server side of a socket: CURVE with this key pair, ZAP domain "roadlux".
void make_curve_server(zmq::socket_t& socket, const CurveKeyPair& server);
// The client side: its own pair and the server's public key.
void make_curve_client(zmq::socket_t& socket, const CurveKeyPair& client, const std::string& server_public_key);

// Client options shared by send, ctl, record and replay: both empty, or both set.
struct CurveClientConfig {
  std::string key_file;         // --curve-key CLIENT.key
  std::string server_key_file;  // --curve-server SERVER.pub
  bool enabled() const { return !key_file.empty() || !server_key_file.empty(); }
};
struct CurveClientKeys {
  CurveKeyPair client;
  std::string server_public_key;
};
// Reads both files; an error when only one of the two was given.
Result<std::optional<CurveClientKeys>> load_curve_client(const CurveClientConfig& cfg);

// The ZAP handler: a thread with a REP socket on inproc://zeromq.zap.01 in `ctx`, answering
// every CURVE handshake of that context's sockets: 200 for a key in `allowed`, 400 otherwise.
// Must exist before the sockets bind. Stops and joins in its destructor.
class ZapHandler {
 public:
  ZapHandler(zmq::context_t& ctx, std::map<std::string, std::string> allowed);
  ~ZapHandler();
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;
  uint64_t accepted() const { return accepted_; }
  uint64_t denied() const { return denied_; }

 private:
  void run();
  zmq::socket_t socket_;
  std::map<std::string, std::string> allowed_;  // Z85 public key -> name
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> accepted_{0}, denied_{0};
  std::thread thread_;
};

// True for endpoints only this host can reach: tcp on 127.0.0.0/8, ::1 or localhost; ipc; inproc.
bool is_local_endpoint(const std::string& endpoint);

}  // namespace roadlux::protocol
