#include "dds/security.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "dds/dds_support.h"

namespace ase::dds {

namespace fs = std::filesystem;

std::string security_dir(const std::string& option) {
  if (!option.empty()) return option;
  const char* env = std::getenv("ASE_SECURITY");
  return env != nullptr ? std::string(env) : std::string();
}

const char* to_string(Role role) {
  switch (role) {
    case Role::kServer: return "server";
    case Role::kAnalyst: return "analyst";
    case Role::kObserver: return "observer";
  }
  return "?";
}

namespace {
void require_readable(const fs::path& file, const std::string& dir) {
  std::ifstream in(file);
  if (!in) {
    throw DdsError("security enclave " + dir + ": cannot read " + file.string() +
                   (fs::exists(file) ? "" : " (no such file; make the enclave with deploy/security/keystore.sh add)"));
  }
}
}  // namespace

Enclave read_enclave(const std::string& dir) {
  std::error_code ec;
  const fs::path abs = fs::absolute(fs::path(dir), ec).lexically_normal();
  if (ec || !fs::is_directory(abs)) {
    throw DdsError("security enclave " + dir + ": no such directory (give KEYSTORE/NAME, made by "
                   "deploy/security/keystore.sh add KEYSTORE NAME)");
  }
  Enclave e;
  e.dir = abs.string();
  if (!e.dir.empty() && e.dir.back() == '/') e.dir.pop_back();
  e.name = fs::path(e.dir).filename().string();
  for (const char* f : {"identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem", "governance.p7s",
                        "permissions.p7s", "role"}) {
    require_readable(abs / f, dir);
  }
  std::ifstream role_file(abs / "role");
  std::string role;
  role_file >> role;
  if (role == "server") e.role = Role::kServer;
  else if (role == "analyst") e.role = Role::kAnalyst;
  else if (role == "observer") e.role = Role::kObserver;
  else
    throw DdsError("security enclave " + dir + ": " + (abs / "role").string() + " says '" + role +
                   "', expected server, analyst or observer");
  e.has_crl = fs::exists(abs / "crl.pem");
  if (e.has_crl) require_readable(abs / "crl.pem", dir);
  return e;
}

void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const Enclave& e) {
  auto& props = qos.properties().properties();
  auto add = [&](const std::string& key, const std::string& value) { props.emplace_back(key, value); };
  // Fast DDS takes file URIs with an absolute path (DESIGN.md).
  auto uri = [&](const char* file) { return "file://" + e.dir + "/" + file; };
  add("dds.sec.auth.plugin", "builtin.PKI-DH");
  add("dds.sec.auth.builtin.PKI-DH.identity_ca", uri("identity_ca.cert.pem"));
  add("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri("cert.pem"));
  add("dds.sec.auth.builtin.PKI-DH.private_key", uri("key.pem"));
  if (e.has_crl) add("dds.sec.auth.builtin.PKI-DH.identity_crl", uri("crl.pem"));
  add("dds.sec.access.plugin", "builtin.Access-Permissions");
  add("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri("permissions_ca.cert.pem"));
  add("dds.sec.access.builtin.Access-Permissions.governance", uri("governance.p7s"));
  add("dds.sec.access.builtin.Access-Permissions.permissions", uri("permissions.p7s"));
  add("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace ase::dds
