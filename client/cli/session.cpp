#include <unistd.h>

#include <filesystem>

#include "cli/commands.h"
#include "core/errors.h"

namespace ase::cli {

Session::~Session() {
  client.reset();
  if (local) local->stop();
}

Session open_session(GlobalOptions& global) {
  Session s;
  if (global.embedded) {
    server::ServerOptions so;
    so.domain = 200 + static_cast<int>(getpid() % 30);  // private domain (200-229), loopback only
    so.profile = global.client.profile;
    so.id = "embedded-" + std::to_string(getpid());
    // A private, in-process domain on loopback: no enclave (the identity, if
    // any, is still the client id).
    global.client.security.clear();
    s.local = std::make_unique<server::ReductionServer>(so);
    global.client.domain = so.domain;
    global.client.server = so.id;
  }
  s.client = std::make_unique<Client>(global.client);
  s.timeout = std::chrono::milliseconds(static_cast<long long>(global.timeout_s * 1000));
  return s;
}

}  // namespace ase::cli
