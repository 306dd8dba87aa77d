#pragma once
// A Server on its own thread with its own GL context, for the demo, benchmarks and tests.
// Clients talk to it over real ZeroMQ sockets on loopback, exactly as to `roadlux serve`.

#include <string>
#include <thread>

#include "roadlux/visual_server/server.hpp"

namespace roadlux::visual_server {

class InProcessServer {
 public:
  // Binds tcp://127.0.0.1:* for both sockets unless the config names endpoints.
  explicit InProcessServer(ServerConfig config);
  ~InProcessServer();  // stops and joins
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  const Endpoints& endpoints() const { return endpoints_; }
  void stop();

 private:
  Server server_;
  std::thread thread_;
  Endpoints endpoints_;
  bool ok_ = false;
  std::string error_;
};

}  // namespace roadlux::visual_server
