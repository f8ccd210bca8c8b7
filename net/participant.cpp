#include "net/participant.h"

#include <cstdlib>
#include <filesystem>

#include "net/dds_check.h"
#include "net/limits.h"

namespace motiontrack::net {

std::string default_dds_config() {
  if (const char* env = std::getenv("MOTIONTRACK_DDS_CONFIG"))
    return env;
  return std::string(MOTIONTRACK_SOURCE_DIR) + "/configs/cyclonedds-loopback.xml";
}

namespace {

// The participant's security properties (DDS Security 1.1, section 9.3.1
// and 9.4.1.3: dds.sec.*), every file checked before DDS sees it.
void set_security(dds_qos_t* q, const DdsSecurity& s) {
  if (const std::string why = security_problem(s); !why.empty())
    throw std::runtime_error("DDS security: " + why);
  const auto file = [&](const std::string& name) {
    return "file:" + std::filesystem::absolute(std::filesystem::path(s.dir) / name).string();
  };
  const std::string plugins = MOTIONTRACK_DDS_SECURITY_PLUGINS;
  if (plugins.empty())
    throw std::runtime_error(
        "DDS security: Cyclone DDS's security plugins were not found at build time");
  const auto lib = [&](const std::string& kind, const std::string& name, const std::string& what) {
    dds_qset_prop(q, ("dds.sec." + kind + ".library.path").c_str(),
                  (plugins + "/libdds_security_" + name + ".so").c_str());
    dds_qset_prop(q, ("dds.sec." + kind + ".library.init").c_str(), ("init_" + what).c_str());
    dds_qset_prop(q, ("dds.sec." + kind + ".library.finalize").c_str(),
                  ("finalize_" + what).c_str());
  };
  lib("auth", "auth", "authentication");
  lib("access", "ac", "access_control");
  lib("crypto", "crypto", "crypto");
  dds_qset_prop(q, "dds.sec.auth.identity_ca", file("identity_ca.pem").c_str());
  dds_qset_prop(q, "dds.sec.auth.identity_certificate", file(s.identity + ".cert.pem").c_str());
  dds_qset_prop(q, "dds.sec.auth.private_key", file(s.identity + ".key.pem").c_str());
  dds_qset_prop(q, "dds.sec.access.permissions_ca", file("permissions_ca.pem").c_str());
  dds_qset_prop(q, "dds.sec.access.governance", file("governance.p7s").c_str());
  dds_qset_prop(q, "dds.sec.access.permissions", file("permissions.p7s").c_str());
}

} // namespace

std::string security_problem(const DdsSecurity& s) {
  namespace fs = std::filesystem;
  if (s.identity.empty() || s.identity.find('/') != std::string::npos)
    return "identity '" + printable(s.identity, 200) + "' is not a file name in " +
           printable(s.dir, 500);
  for (const std::string& f : {std::string("identity_ca.pem"), std::string("permissions_ca.pem"),
                               std::string("governance.p7s"), std::string("permissions.p7s"),
                               s.identity + ".cert.pem", s.identity + ".key.pem"}) {
    // The error_code overload: a name the system refuses (too long, a loop
    // of links) is "not found", not an exception out of the config check.
    std::error_code ec;
    if (!fs::is_regular_file(fs::path(s.dir) / f, ec))
      return printable((fs::path(s.dir) / f).string(), 500) +
             " not found (scripts/make-dds-security.sh makes the folder)";
  }
  return {};
}

Participant::Participant(const std::string& config, uint32_t domain, const DdsSecurity& security) {
  std::string uri = config;
  if (uri.empty()) {
    const char* env = std::getenv("CYCLONEDDS_URI");
    uri = env && *env ? env : default_dds_config();
  }
  if (uri.find('<') == std::string::npos && uri.rfind("file://", 0) != 0) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(uri, ec))
      throw std::runtime_error("DDS config " + printable(uri, 500) + " does not exist");
    uri = "file://" + std::filesystem::absolute(uri).string();
  }
  config_ = uri;
  // Cyclone DDS reads its configuration from CYCLONEDDS_URI when the domain
  // is first created in the process. Set here, before any participant
  // exists, so that the default is the loopback-only file even when the
  // caller set nothing (and an explicit config wins over the environment).
  ::setenv("CYCLONEDDS_URI", uri.c_str(), 1);
  Qos qos;
  if (security.enabled())
    set_security(qos.q, security);
  participant_ = check(dds_create_participant(domain, qos.q, nullptr),
                       security.enabled() ? "dds_create_participant (with DDS Security: a "
                                            "certificate, key or signed document was refused)"
                                          : "dds_create_participant");
}

Participant::~Participant() {
  dds_delete(participant_);
}

} // namespace motiontrack::net
