#include "roadlux/visual_server/in_process_server.hpp"

#include <future>

namespace roadlux::visual_server {

namespace {
ServerConfig with_ephemeral_ports(ServerConfig c) {
  if (c.state_endpoint == ServerConfig{}.state_endpoint) c.state_endpoint = "tcp://127.0.0.1:*";
  if (c.control_endpoint == ServerConfig{}.control_endpoint) c.control_endpoint = "tcp://127.0.0.1:*";
  return c;
}
}  // namespace

InProcessServer::InProcessServer(ServerConfig config) : server_(with_ephemeral_ports(std::move(config))) {
  std::promise<bool> ready;
  auto ready_future = ready.get_future();
  thread_ = std::thread([this, &ready] {
    bool signalled = false;
    const auto ran = server_.run([&](const Endpoints& ep) {
      endpoints_ = ep;
      signalled = true;
      ready.set_value(true);
    });
    if (!signalled) {
      error_ = ran ? std::string("server stopped before binding") : ran.message();
      ready.set_value(false);
    }
  });
  ok_ = ready_future.get();
}

void InProcessServer::stop() {
  server_.stop();
  if (thread_.joinable()) thread_.join();
}

InProcessServer::~InProcessServer() { stop(); }

}  // namespace roadlux::visual_server
