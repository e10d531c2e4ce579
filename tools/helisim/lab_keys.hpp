#pragma once
/// @file lab_keys.hpp
/// `helisim lab keys`: the DDS Security material of a lab (OMG DDS Security 1.1, the builtin PKI-DH, Access-Permissions
/// and AES-GCM-GMAC plugins as Cyclone DDS 0.10 implements them), made with the openssl command. One identity CA and
/// one permissions CA; per identity an ECDSA P-256 certificate and key and a permissions document signed (S/MIME) by
/// the permissions CA; one signed governance document; a CRL of the revoked identities. `helisim run --security DIR`
/// gives each service its identity (security_uri). Layout and choices: docs/security.md.
#include <ostream>
#include <string>
#include <vector>

namespace helisim::cli {

struct LabKeysOptions {
  std::string out;                        ///< the directory made (it must not exist, or be empty)
  std::vector<std::string> services;      ///< identities named after roles (registry.hpp) or "viewer"
  std::vector<std::string> hosts;         ///< NAME=HOST: the certificate's subjectAltName and OU name the host
  std::vector<std::string> outside;       ///< ROLE: an identity "outside-ROLE" with the role's permissions
  std::vector<std::string> expired;       ///< NAME:ROLE: an identity whose certificate expired yesterday
  std::vector<std::string> revoked;       ///< NAME:ROLE: an identity issued, then revoked (in ca/crl.pem)
  int days = 365;                         ///< validity of the CAs, certificates, permissions and CRL [days]
  int max_domain = 230;                   ///< governance and permissions cover domains 0..max_domain
  /// The topics' data_protection_kind in the governance: "encrypt" (AES-GCM: confidential and authenticated) or
  /// "sign" (GMAC: authenticated, readable on the wire, cheaper).
  std::string data_protection = "encrypt";
};

/// Makes the directory. Bad options: RunInputError-like exit 2 with the reason on `err`; openssl failing: exit 1.
int lab_keys_command(const LabKeysOptions& o, std::ostream& out, std::ostream& err);

/// The files `helisim run --security DIR` needs for identity `name`, relative to DIR (CAs, governance, CRL and the
/// identity's certificate, key and signed permissions).
std::vector<std::string> security_files(const std::string& name);

/// The <Security> configuration of identity `name` from DIR, as a Cyclone DDS XML document (merged after the run's
/// other configuration in CYCLONEDDS_URI). `plugin_dir` holds libdds_security_{auth,ac,crypto}.so ("": the
/// library path).
std::string security_xml(const std::string& dir, const std::string& name, const std::string& plugin_dir);

/// The directory of Cyclone DDS's security plugins (HELISIM_DDS_SECURITY_DIR, else Debian's libddsc0debian and the
/// usual library directories), or "" when none has all three.
std::string security_plugin_dir();

}  // namespace helisim::cli
