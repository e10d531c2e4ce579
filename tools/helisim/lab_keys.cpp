// `helisim lab keys`: a lab's DDS Security material made with the openssl command (docs/security.md).
#include "lab_keys.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "registry.hpp"

extern char** environ;

namespace helisim::cli {

namespace {

namespace fs = std::filesystem;

struct BadOption : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// What an identity may publish and subscribe to: its role's topics (registry.hpp), publish on health, which every
/// helisim service writes, and subscribe on participant, which an outside participant reads to join. The viewer (`helisim run --flightgear`) reads truth and the clock, and writes nothing.
struct Grant {
  std::vector<std::string> publish, subscribe;
};

Grant grant_of(const std::string& role) {
  using namespace helisim::runtime::names;
  if (role == "viewer") return {{}, {kTruth, kFrameClock}};
  // helisim-pilot (`helisim run --pilot`): publishes the sticks, reads the clock (its frames' times); no frame waits
  // for it, so it writes no frame_done.
  if (role == "pilot") return {{kPilot, kHealth}, {kFrameClock, kParticipant}};
  const helisim::runtime::Role* r = helisim::runtime::find_role(role);
  Grant g{r->writes, r->reads};
  if (std::find(g.publish.begin(), g.publish.end(), kHealth) == g.publish.end()) g.publish.push_back(kHealth);
  // The contract's start-up: every participant learns the run id, mode and safe command from the announcements.
  if (std::find(g.subscribe.begin(), g.subscribe.end(), kParticipant) == g.subscribe.end())
    g.subscribe.push_back(kParticipant);
  // The recorder records the optional pilot topic (helisim-pilot's sticks) whether or not a pilot flies; the
  // controller flies them when it does.
  if (role == "recorder" || role == "controller") g.subscribe.push_back(kPilot);
  return g;
}

bool known_role(const std::string& role) {
  return role == "viewer" || role == "pilot" || helisim::runtime::find_role(role) != nullptr;
}

std::string role_names() { return "dynamics, " + helisim::runtime::participant_role_names() + ", viewer, pilot"; }

/// A name that goes into file names, a certificate's subject and CYCLONEDDS_URI (comma-separated) unharmed.
bool plain_name(const std::string& s) {
  return !s.empty() && s.size() <= 64 &&
         std::all_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'; }) &&
         s[0] != '.' && s[0] != '-';
}

std::string utc(std::time_t t, const char* format) {
  char buf[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(buf, sizeof buf, format, &tm);
  return buf;
}

/// Runs openssl with `args`; its output goes to `log`. Throws with the log's text when it fails.
void openssl(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<char*> argv{const_cast<char*>("openssl")};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, "openssl", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  if (rc != 0) throw std::runtime_error("cannot run openssl (Debian package openssl)");
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    throw std::runtime_error("openssl " + args.front() + " failed:\n" + text.str());
  }
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p);
  f << text;
  if (!f) throw std::runtime_error(p.string() + ": cannot be written");
}

std::string domains_xml(int max_domain, const std::string& indent) {
  return indent + "<domains><id_range><min>0</min><max>" + std::to_string(max_domain) + "</max></id_range></domains>\n";
}

/// The governance: no unauthenticated participant; discovery, liveliness, every RTPS message and every topic's
/// submessages authenticated (SIGN), the topics' data encrypted (ENCRYPT: truth and commands are not readable on a
/// shared lab network; AES-GCM authenticates them as well) or, with `data_kind` "SIGN", only authenticated; read and
/// write access control on every topic.
std::string governance_xml(int max_domain, const std::string& data_kind) {
  std::ostringstream s;
  s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd\">\n"
       "  <domain_access_rules>\n    <domain_rule>\n"
    << domains_xml(max_domain, "      ")
    << "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
       "      <enable_join_access_control>true</enable_join_access_control>\n"
       "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
       "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
       "      <rtps_protection_kind>SIGN</rtps_protection_kind>\n"
       "      <topic_access_rules>\n        <topic_rule>\n"
       "          <topic_expression>*</topic_expression>\n"
       "          <enable_discovery_protection>true</enable_discovery_protection>\n"
       "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
       "          <enable_read_access_control>true</enable_read_access_control>\n"
       "          <enable_write_access_control>true</enable_write_access_control>\n"
       "          <metadata_protection_kind>SIGN</metadata_protection_kind>\n"
       "          <data_protection_kind>"
    << data_kind << "</data_protection_kind>\n"
       "        </topic_rule>\n      </topic_access_rules>\n"
       "    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
  return s.str();
}

std::string topics_xml(const char* what, const std::vector<std::string>& topics) {
  if (topics.empty()) return "";
  std::string s = std::string("        <") + what + ">\n          <topics>\n";
  for (const auto& t : topics) s += "            <topic>" + t + "</topic>\n";
  return s + "          </topics>\n        </" + what + ">\n";
}

/// One grant, default DENY: the identity `subject` may publish and subscribe to its role's topics only.
std::string permissions_xml(const std::string& name, const std::string& subject, const Grant& g, int max_domain,
                            std::time_t from, std::time_t until) {
  std::ostringstream s;
  s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd\">\n"
       "  <permissions>\n    <grant name=\""
    << name << "\">\n      <subject_name>" << subject << "</subject_name>\n      <validity>\n        <not_before>"
    << utc(from, "%Y-%m-%dT%H:%M:%S") << "</not_before>\n        <not_after>" << utc(until, "%Y-%m-%dT%H:%M:%S")
    << "</not_after>\n      </validity>\n      <allow_rule>\n"
    << domains_xml(max_domain, "        ") << topics_xml("publish", g.publish) << topics_xml("subscribe", g.subscribe)
    << "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
  return s.str();
}

std::vector<std::string> split(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream s(list);
  for (std::string item; std::getline(s, item, ',');) out.push_back(item);
  return out;
}

struct Identity {
  std::string name, role, host;
  enum { valid, expired, revoked } kind = valid;
};

std::vector<Identity> checked(const LabKeysOptions& o) {
  if (o.out.empty()) throw BadOption("--out DIR is required");
  if (o.out.find_first_of(",<>&\"'") != std::string::npos)
    throw BadOption("--out '" + o.out + "': no ',', '<', '>', '&' or quotes (the path goes into CYCLONEDDS_URI and XML)");
  if (fs::exists(o.out) && !(fs::is_directory(o.out) && fs::is_empty(o.out)))
    throw BadOption("--out '" + o.out + "': exists and is not an empty directory (keys are never overwritten)");
  if (o.data_protection != "encrypt" && o.data_protection != "sign")
    throw BadOption("--data-protection '" + o.data_protection + "': encrypt or sign");
  if (o.days < 1 || o.days > 36500) throw BadOption("--days " + std::to_string(o.days) + ": between 1 and 36500");
  if (o.services.empty()) throw BadOption("--services: at least one of " + role_names());
  std::vector<Identity> ids;
  std::set<std::string> names;
  auto add = [&](Identity id, const std::string& option) {
    if (!plain_name(id.name))
      throw BadOption(option + " '" + id.name + "': a name of letters, digits, '-', '_' and '.'");
    if (!known_role(id.role)) throw BadOption(option + " '" + id.role + "': a role is one of " + role_names());
    if (!names.insert(id.name).second) throw BadOption(option + " '" + id.name + "': given twice");
    ids.push_back(id);
  };
  for (const auto& list : o.services)
    for (const auto& s : split(list)) add({s, s, "", Identity::valid}, "--services");
  for (const auto& list : o.outside)
    for (const auto& r : split(list)) {
      if (r == "dynamics" || !known_role(r) || r == "viewer" || r == "pilot")
        throw BadOption("--outside '" + r + "': one of " + helisim::runtime::participant_role_names());
      add({"outside-" + r, r, "", Identity::valid}, "--outside");
    }
  for (const auto* list : {&o.expired, &o.revoked})
    for (const auto& items : *list)
      for (const auto& item : split(items)) {
        const std::string option = list == &o.expired ? "--expired" : "--revoked";
        const auto colon = item.find(':');
        if (colon == std::string::npos) throw BadOption(option + " '" + item + "': expected NAME:ROLE");
        add({item.substr(0, colon), item.substr(colon + 1), "",
             list == &o.expired ? Identity::expired : Identity::revoked},
            option);
      }
  for (const auto& items : o.hosts)
    for (const auto& item : split(items)) {
      const auto eq = item.find('=');
      if (eq == std::string::npos) throw BadOption("--hosts '" + item + "': expected NAME=HOST");
      const std::string name = item.substr(0, eq), host = item.substr(eq + 1);
      auto it = std::find_if(ids.begin(), ids.end(), [&](const Identity& i) { return i.name == name; });
      if (it == ids.end()) throw BadOption("--hosts '" + item + "': no identity '" + name + "' is made");
      if (!plain_name(host)) throw BadOption("--hosts '" + item + "': a host name or IPv4 address");
      if (!it->host.empty()) throw BadOption("--hosts '" + item + "': '" + name + "' has a host already");
      it->host = host;
    }
  return ids;
}

bool is_ipv4(const std::string& h) {
  int dots = 0;
  for (char c : h)
    if (c == '.') ++dots;
    else if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  return dots == 3;
}

}  // namespace

std::vector<std::string> security_files(const std::string& name) {
  return {"ca/identity_ca.pem", "ca/permissions_ca.pem", "ca/crl.pem", "governance.p7s",
          name + "/cert.pem",   name + "/key.pem",       name + "/permissions.p7s"};
}

std::string security_plugin_dir() {
  std::vector<std::string> dirs;
  if (const char* d = std::getenv("HELISIM_DDS_SECURITY_DIR")) dirs.push_back(d);
  for (const char* d : {"/usr/lib/x86_64-linux-gnu/libddsc0debian", "/usr/lib/aarch64-linux-gnu/libddsc0debian",
                        "/usr/lib/x86_64-linux-gnu", "/usr/local/lib", "/usr/lib"})
    dirs.push_back(d);
  for (const auto& d : dirs) {
    bool all = true;
    for (const char* lib : {"auth", "ac", "crypto"})
      all = all && fs::exists(fs::path(d) / ("libdds_security_" + std::string(lib) + ".so"));
    if (all) return d;
  }
  return "";
}

std::string security_xml(const std::string& dir, const std::string& name, const std::string& plugin_dir) {
  const fs::path d = fs::absolute(dir);
  auto file = [&](const std::string& rel) { return "file:" + (d / rel).string(); };
  auto lib = [&](const char* l) {  // no directory: Cyclone loads libdds_security_L.so from the library path
    return plugin_dir.empty() ? "dds_security_" + std::string(l)
                              : (fs::path(plugin_dir) / ("libdds_security_" + std::string(l) + ".so")).string();
  };
  std::ostringstream s;
  s << "<CycloneDDS xmlns=\"https://cdds.io/config\"><Domain Id=\"any\"><Security>\n"
       "  <Authentication>\n    <Library path=\""
    << lib("auth") << "\" initFunction=\"init_authentication\" finalizeFunction=\"finalize_authentication\"/>\n"
    << "    <IdentityCA>" << file("ca/identity_ca.pem") << "</IdentityCA>\n"
    << "    <IdentityCertificate>" << file(name + "/cert.pem") << "</IdentityCertificate>\n"
    << "    <PrivateKey>" << file(name + "/key.pem") << "</PrivateKey>\n"
    << "    <CRL>" << file("ca/crl.pem") << "</CRL>\n  </Authentication>\n"
    << "  <AccessControl>\n    <Library path=\"" << lib("ac")
    << "\" initFunction=\"init_access_control\" finalizeFunction=\"finalize_access_control\"/>\n"
    << "    <PermissionsCA>" << file("ca/permissions_ca.pem") << "</PermissionsCA>\n"
    << "    <Governance>" << file("governance.p7s") << "</Governance>\n"
    << "    <Permissions>" << file(name + "/permissions.p7s") << "</Permissions>\n  </AccessControl>\n"
    << "  <Cryptographic>\n    <Library path=\"" << lib("crypto")
    << "\" initFunction=\"init_crypto\" finalizeFunction=\"finalize_crypto\"/>\n  </Cryptographic>\n"
    << "</Security></Domain></CycloneDDS>\n";
  return s.str();
}

int lab_keys_command(const LabKeysOptions& o, std::ostream& out, std::ostream& err) {
  std::vector<Identity> ids;
  try {
    ids = checked(o);
  } catch (const BadOption& e) {
    err << "helisim lab keys: " << e.what() << "\n";
    return 2;
  }
  const fs::path dir = fs::absolute(o.out);
  const fs::path ca = dir / "ca";
  const fs::path log = ca / "openssl.log";
  try {
    fs::create_directories(ca / "newcerts");
    fs::permissions(dir, fs::perms::owner_all);
    write_file(ca / "index.txt", "");
    write_file(ca / "serial", "1000\n");
    write_file(ca / "crlnumber", "1000\n");
    const std::string days = std::to_string(o.days);
    // openssl ca: its database records every certificate issued, and which are revoked, for the CRL.
    write_file(ca / "identity_ca.cnf",
               "[ ca ]\ndefault_ca = lab\n[ lab ]\ndir = " + ca.string() +
                   "\ndatabase = $dir/index.txt\nnew_certs_dir = $dir/newcerts\nserial = $dir/serial\n"
                   "crlnumber = $dir/crlnumber\ncertificate = $dir/identity_ca.pem\nprivate_key = $dir/identity_ca.key\n"
                   "default_md = sha256\ndefault_crl_days = " + days +
                   "\npolicy = any\nunique_subject = no\ncopy_extensions = copy\nemail_in_dn = no\n"
                   "[ any ]\norganizationName = supplied\norganizationalUnitName = optional\ncommonName = supplied\n"
                   "[ identity ]\nbasicConstraints = critical, CA:FALSE\nkeyUsage = critical, digitalSignature, keyAgreement\n"
                   "[ identity_ca ]\nbasicConstraints = critical, CA:TRUE\nkeyUsage = critical, keyCertSign, cRLSign\n"
                   "subjectKeyIdentifier = hash\n"
                   "[ permissions_ca ]\nbasicConstraints = critical, CA:TRUE\nkeyUsage = critical, digitalSignature, "
                   "keyCertSign\nsubjectKeyIdentifier = hash\n");
    const std::vector<std::string> ec = {"-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"};
    const std::time_t now = std::time(nullptr);
    // Each CA is valid from three days back (self-signed by `openssl ca -selfsign`, which, unlike `req -x509`,
    // takes a start date): an identity that expired (--expired: two days ago to yesterday) was once valid under
    // it, so a participant whose clock is behind may take it as valid, and only the other side's check of the
    // date refuses it.
    const std::time_t ca_from = now - 3 * 86400, ca_until = now + static_cast<std::time_t>(o.days) * 86400;
    auto make_ca = [&](const std::string& stem, const std::string& cn, const std::string& extensions) {
      std::vector<std::string> req = {"req", "-new"};
      req.insert(req.end(), ec.begin(), ec.end());
      req.insert(req.end(), {"-subj", "/O=helisim/CN=" + cn, "-keyout", (ca / (stem + ".key")).string(), "-out",
                             (ca / (stem + ".csr")).string()});
      openssl(req, log);
      openssl({"ca", "-batch", "-selfsign", "-notext", "-config", (ca / "identity_ca.cnf").string(), "-keyfile",
               (ca / (stem + ".key")).string(), "-extensions", extensions, "-startdate", utc(ca_from, "%Y%m%d%H%M%SZ"),
               "-enddate", utc(ca_until, "%Y%m%d%H%M%SZ"), "-in", (ca / (stem + ".csr")).string(), "-out",
               (ca / (stem + ".pem")).string()},
              log);
      fs::remove(ca / (stem + ".csr"));
    };
    make_ca("identity_ca", "helisim lab identity CA", "identity_ca");
    // The permissions CA signs the documents itself (S/MIME): that needs digitalSignature.
    make_ca("permissions_ca", "helisim lab permissions CA", "permissions_ca");
    auto smime_sign = [&](const fs::path& in, const fs::path& signed_out) {
      openssl({"smime", "-sign", "-text", "-in", in.string(), "-out", signed_out.string(), "-signer",
               (ca / "permissions_ca.pem").string(), "-inkey", (ca / "permissions_ca.key").string()},
              log);
    };
    write_file(dir / "governance.xml", governance_xml(o.max_domain, o.data_protection == "sign" ? "SIGN" : "ENCRYPT"));
    smime_sign(dir / "governance.xml", dir / "governance.p7s");

    // Every certificate and permissions document starts with the CAs, three days back: a host whose clock is behind
    // still accepts what was made just now, and a participant whose clock is set back to when an expired identity
    // was valid (security_test) still sees the services' identities as valid, so that only the services' own check
    // of the date stands between it and the run.
    const std::time_t from = ca_from, until = ca_until;
    for (const Identity& id : ids) {
      const fs::path d = dir / id.name;
      fs::create_directories(d);
      const std::string subj = "/O=helisim" + (id.host.empty() ? "" : "/OU=" + id.host) + "/CN=" + id.name;
      const std::string subject = "CN=" + id.name + (id.host.empty() ? "" : ",OU=" + id.host) + ",O=helisim";
      std::vector<std::string> req = {"req", "-new"};
      req.insert(req.end(), ec.begin(), ec.end());
      req.insert(req.end(), {"-subj", subj, "-keyout", (d / "key.pem").string(), "-out", (d / "cert.csr").string()});
      if (!id.host.empty())
        req.insert(req.end(), {"-addext", "subjectAltName=" + std::string(is_ipv4(id.host) ? "IP:" : "DNS:") + id.host});
      openssl(req, log);
      // An expired identity: valid from two days ago to yesterday; every other one from an hour ago for --days.
      const std::time_t c_from = id.kind == Identity::expired ? now - 2 * 86400 : from;
      const std::time_t c_until = id.kind == Identity::expired ? now - 86400 : until;
      openssl({"ca", "-batch", "-notext", "-config", (ca / "identity_ca.cnf").string(), "-extensions", "identity",
               "-startdate", utc(c_from, "%Y%m%d%H%M%SZ"), "-enddate", utc(c_until, "%Y%m%d%H%M%SZ"), "-in",
               (d / "cert.csr").string(), "-out", (d / "cert.pem").string()},
              log);
      fs::remove(d / "cert.csr");
      if (id.kind == Identity::revoked)
        openssl({"ca", "-config", (ca / "identity_ca.cnf").string(), "-revoke", (d / "cert.pem").string(),
                 "-crl_reason", "keyCompromise"},
                log);
      // The permissions stay valid for an expired or revoked identity: only its certificate is what is wrong.
      write_file(d / "permissions.xml",
                 permissions_xml(id.name, subject, grant_of(id.role), o.max_domain, from, until));
      smime_sign(d / "permissions.xml", d / "permissions.p7s");
      write_file(d / "role", id.role + "\n");
      // For a participant helisim run does not start (an outside role): CYCLONEDDS_URI=file://LAB.xml,file://this
      write_file(d / "security.xml", security_xml(dir.string(), id.name, security_plugin_dir()));
    }
    openssl({"ca", "-gencrl", "-config", (ca / "identity_ca.cnf").string(), "-out", (ca / "crl.pem").string()}, log);
    for (const auto& p : fs::recursive_directory_iterator(dir))
      if (p.path().extension() == ".key" || p.path().filename() == "key.pem")
        fs::permissions(p.path(), fs::perms::owner_read | fs::perms::owner_write);
  } catch (const std::exception& e) {
    err << "helisim lab keys: " << e.what() << "\n";
    return 1;
  }
  out << "helisim lab keys: " << dir.string() << ": identity and permissions CAs, governance.p7s, ca/crl.pem, and";
  for (const auto& id : ids)
    out << " " << id.name << (id.kind == Identity::expired ? " (expired)" : id.kind == Identity::revoked ? " (revoked)" : "");
  out << "\n";
  return 0;
}

}  // namespace helisim::cli
