#include "roadlux/protocol/curve.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

namespace roadlux::protocol {
namespace fs = std::filesystem;

namespace {

constexpr size_t kZ85KeyChars = 40;
constexpr uintmax_t kMaxKeyFileBytes = 4096;

bool is_z85_key(const std::string& s) {
  if (s.size() != kZ85KeyChars) return false;
  uint8_t bin[32];
  return zmq_z85_decode(bin, s.c_str()) != nullptr;
}

// Creates `path` with `mode`, refusing to replace anything (O_EXCL), and writes all of it.
Result<void> write_new_file(const fs::path& path, const std::string& text, mode_t mode) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0)
    return make_error(fmt::format("{}: cannot create it: {}{}", path.string(), std::strerror(errno),
                                  errno == EEXIST ? " (remove it first, or choose another name)" : ""));
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += static_cast<size_t>(n);
  }
  const bool ok = done == text.size() && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok) {
    ::unlink(path.c_str());
    return make_error(fmt::format("{}: short write", path.string()));
  }
  return {};
}

}  // namespace

Result<CurveKeyPair> generate_curve_key_pair() {
  char pub[kZ85KeyChars + 1], sec[kZ85KeyChars + 1];
  if (zmq_curve_keypair(pub, sec) != 0)
    return make_error(fmt::format("cannot make a CURVE key pair: {} (libzmq built without libsodium?)", zmq_strerror(zmq_errno())));
  return CurveKeyPair{pub, sec};
}

Result<void> write_curve_key_files(const fs::path& name, const CurveKeyPair& keys) {
  const fs::path key = fs::path(name.string() + ".key"), pub = fs::path(name.string() + ".pub");
  for (const fs::path& p : {key, pub}) {
    std::error_code ec;
    if (fs::exists(fs::symlink_status(p, ec)))
      return make_error(fmt::format("{}: exists; roadlux keygen never overwrites a key (remove it first)", p.string()));
  }
  const std::string key_text = fmt::format(
      "# roadlux CURVE key pair. SECRET: keep this file private; give {} to the other side.\n"
      "public-key = \"{}\"\nsecret-key = \"{}\"\n",
      pub.filename().string(), keys.public_key, keys.secret_key);
  const std::string pub_text = fmt::format("# roadlux CURVE public key\npublic-key = \"{}\"\n", keys.public_key);
  if (auto w = write_new_file(key, key_text, 0600); !w) return w;
  if (auto w = write_new_file(pub, pub_text, 0644); !w) {
    ::unlink(key.c_str());
    return w;
  }
  return {};
}

Result<CurveKeyPair> read_curve_key_file(const fs::path& path, bool need_secret) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::is_regular_file(st))
    return make_error(fmt::format("{}: not a readable regular file", path.string()));
  if (fs::file_size(path, ec) > kMaxKeyFileBytes)
    return make_error(fmt::format("{}: larger than {} bytes; not a roadlux key file", path.string(), kMaxKeyFileBytes));
  std::ifstream in(path);
  if (!in) return make_error(fmt::format("{}: cannot open it", path.string()));
  CurveKeyPair keys;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    const size_t eq = line.find('=');
    if (eq == std::string::npos)
      return make_error(fmt::format("{}:{}: expected `public-key = \"...\"` or `secret-key = \"...\"`", path.string(), n));
    auto trim = [](std::string s) {
      const size_t a = s.find_first_not_of(" \t\r\""), b = s.find_last_not_of(" \t\r\"");
      return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
    };
    const std::string k = trim(line.substr(0, eq)), v = trim(line.substr(eq + 1));
    std::string* slot = k == "public-key" ? &keys.public_key : k == "secret-key" ? &keys.secret_key : nullptr;
    if (!slot) return make_error(fmt::format("{}:{}: unknown key `{}` (expected public-key or secret-key)", path.string(), n, k));
    if (!is_z85_key(v))
      return make_error(fmt::format("{}:{}: {} is not a 40-character Z85 key", path.string(), n, k));
    *slot = v;
  }
  if (keys.public_key.empty()) return make_error(fmt::format("{}: no public-key line", path.string()));
  if (need_secret) {
    if (keys.secret_key.empty())
      return make_error(fmt::format("{}: no secret-key line (a .pub file was given where a .key file is needed)", path.string()));
    char derived[kZ85KeyChars + 1];
    if (zmq_curve_public(derived, keys.secret_key.c_str()) != 0 || keys.public_key != derived)
      return make_error(fmt::format("{}: public-key does not belong to secret-key", path.string()));
  }
  return keys;
}

Result<std::map<std::string, std::string>> read_curve_client_keys(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return make_error(fmt::format("{}: not a folder of client .pub files", dir.string()));
  std::map<std::string, std::string> keys;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".pub") continue;
    auto k = read_curve_key_file(e.path(), false);
    if (!k) return k.error();
    keys[k->public_key] = e.path().stem().string();
  }
  if (ec) return make_error(fmt::format("{}: cannot list it: {}", dir.string(), ec.message()));
  if (keys.empty())
    return make_error(fmt::format("{}: holds no .pub file; no client could connect (make one with roadlux keygen)", dir.string()));
  return keys;
}

void make_curve_server(zmq::socket_t& socket, const CurveKeyPair& server) {
  socket.set(zmq::sockopt::zap_domain, "roadlux");
  socket.set(zmq::sockopt::curve_server, true);
  socket.set(zmq::sockopt::curve_secretkey, server.secret_key);
}

void make_curve_client(zmq::socket_t& socket, const CurveKeyPair& client, const std::string& server_public_key) {
  socket.set(zmq::sockopt::curve_serverkey, server_public_key);
  socket.set(zmq::sockopt::curve_publickey, client.public_key);
  socket.set(zmq::sockopt::curve_secretkey, client.secret_key);
}

Result<std::optional<CurveClientKeys>> load_curve_client(const CurveClientConfig& cfg) {
  if (!cfg.enabled()) return std::optional<CurveClientKeys>{};
  if (cfg.key_file.empty() || cfg.server_key_file.empty())
    return make_error("CURVE needs both --curve-key CLIENT.key and --curve-server SERVER.pub");
  auto client = read_curve_key_file(cfg.key_file, true);
  if (!client) return client.error();
  auto server = read_curve_key_file(cfg.server_key_file, false);
  if (!server) return server.error();
  return std::optional<CurveClientKeys>(CurveClientKeys{*client, server->public_key});
}

ZapHandler::ZapHandler(zmq::context_t& ctx, std::map<std::string, std::string> allowed)
    : socket_(ctx, zmq::socket_type::rep), allowed_(std::move(allowed)) {
  socket_.set(zmq::sockopt::linger, 0);
  socket_.bind("inproc://zeromq.zap.01");  // RFC 27's fixed endpoint
  thread_ = std::thread([this] { run(); });
}

ZapHandler::~ZapHandler() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ZapHandler::run() {
  while (!stop_) {
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    try {
      zmq::poll(&item, 1, std::chrono::milliseconds(100));
      if (!(item.revents & ZMQ_POLLIN)) continue;
      std::vector<zmq::message_t> frames;
      for (bool more = true; more && frames.size() < 16;) {  // a request has 7 frames
        zmq::message_t m;
        if (!socket_.recv(m, zmq::recv_flags::none)) break;
        more = m.more();
        frames.push_back(std::move(m));
      }
      const std::string request_id = frames.size() > 1 ? frames[1].to_string() : std::string();
      std::string code = "400", text = "not admitted", user;
      if (frames.size() < 7 || frames[0].to_string() != "1.0") {
        code = "500";
        text = "malformed ZAP request";
      } else if (frames[5].to_string() == "CURVE" && frames[6].size() == 32) {
        char z85[kZ85KeyChars + 1];
        zmq_z85_encode(z85, static_cast<const uint8_t*>(frames[6].data()), 32);
        if (auto it = allowed_.find(z85); it != allowed_.end()) {
          code = "200";
          text = "OK";
          user = it->second;
        }
      }
      (code == "200" ? accepted_ : denied_)++;
      const std::string parts[] = {"1.0", request_id, code, text, user, ""};
      for (size_t i = 0; i < 6; ++i)
        socket_.send(zmq::buffer(parts[i]), i + 1 < 6 ? zmq::send_flags::sndmore : zmq::send_flags::none);
    } catch (const zmq::error_t& e) {
      if (e.num() == ETERM) return;  // the context is closing
      // EINTR and the like: go round again; a REP socket left mid-reply is rebuilt by the next recv's error
    }
  }
}

bool is_local_endpoint(const std::string& endpoint) {
  if (endpoint.starts_with("ipc://") || endpoint.starts_with("inproc://")) return true;
  if (!endpoint.starts_with("tcp://")) return false;
  std::string host = endpoint.substr(6);
  const size_t colon = host.rfind(':');
  if (colon != std::string::npos) host = host.substr(0, colon);
  if (host == "localhost" || host == "[::1]" || host == "::1") return true;
  return host.starts_with("127.");
}

}  // namespace roadlux::protocol
