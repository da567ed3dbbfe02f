#pragma once
// DDS Security for a shared server (Fast DDS 2.9 built-in plugins: PKI-DH
// authentication, Access-Permissions, AES-GCM-GMAC). An enclave is one
// identity's directory, made by deploy/security/keystore.sh add:
//
//   KEYSTORE/NAME/identity_ca.cert.pem    the team's identity CA
//   KEYSTORE/NAME/cert.pem, key.pem       NAME's certificate (CN=NAME) and key
//   KEYSTORE/NAME/permissions_ca.cert.pem the team's permissions CA
//   KEYSTORE/NAME/governance.p7s          the domain's rules, signed
//   KEYSTORE/NAME/permissions.p7s         what NAME may publish and read, signed
//   KEYSTORE/NAME/role                    "server", "analyst" or "observer"
//   KEYSTORE/NAME/crl.pem                 revoked certificates (optional)
//
// The identity is the certificate: an analyst's permissions let it write
// requests, cancels and models, and read statuses and results, only in its
// own partition (dds::client_partition(NAME)), and the server checks that a
// sample's writer is in the partition of the client id the sample names.

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include <string>

namespace ase::dds {

enum class Role { kServer, kAnalyst, kObserver };

struct Enclave {
  std::string dir;   ///< absolute path
  std::string name;  ///< the directory's name: the certificate's CN and the client id
  Role role = Role::kAnalyst;
  bool has_crl = false;
};

/// The enclave to use: `option` (--security) if given, else $ASE_SECURITY,
/// else empty (no security).
std::string security_dir(const std::string& option);

/// Reads an enclave and checks that every file is there and readable.
/// @throws DdsError naming the directory and the missing or unreadable file.
Enclave read_enclave(const std::string& dir);

/// Sets the Fast DDS properties of the three built-in plugins for `enclave`.
void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const Enclave& enclave);

const char* to_string(Role role);

}  // namespace ase::dds
