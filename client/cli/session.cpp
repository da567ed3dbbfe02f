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

ModelArgument read_model_argument(const std::string& command, const std::string& target) {
  ModelArgument a;
  const bool needs_ase = command == "analyze" || command == "synthesize" || command == "study";
  if (std::filesystem::exists(target) && (a.sparse = read_sparse_model_file(target))) {
    if (needs_ase) {
      throw InvalidInput(command + ": " + target + " is a sparse descriptor model; " + command +
                         " needs an ASE model (ase-aeroelastic/1)");
    }
  } else if (std::filesystem::exists(target)) {
    a.model = read_model_file(target);
    if (needs_ase && !a.model->ase) {
      throw InvalidInput(command + ": " + target + " is a plain state space; " + command +
                         " needs an ASE model (ase-aeroelastic/1, e.g. from ase-client generate goland)");
    }
  } else if (command == "publish") {
    throw InvalidInput("publish: cannot read " + target + ": no such file");
  } else if (target.find('/') != std::string::npos || target.find(".json") != std::string::npos ||
             target.find(".mat") != std::string::npos) {
    throw InvalidInput("read_model_file: " + target + ": no such file");
  } else {
    a.model_id = target;
  }
  return a;
}

}  // namespace ase::cli
