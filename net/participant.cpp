#include "net/participant.h"

#include <cstdlib>
#include <filesystem>

#include "net/dds_check.h"

namespace motiontrack::net {

std::string default_dds_config() {
  if (const char* env = std::getenv("MOTIONTRACK_DDS_CONFIG"))
    return env;
  return std::string(MOTIONTRACK_SOURCE_DIR) + "/configs/cyclonedds-loopback.xml";
}

Participant::Participant(const std::string& config, uint32_t domain) {
  std::string uri = config;
  if (uri.empty()) {
    const char* env = std::getenv("CYCLONEDDS_URI");
    uri = env && *env ? env : default_dds_config();
  }
  if (uri.find('<') == std::string::npos && uri.rfind("file://", 0) != 0) {
    if (!std::filesystem::exists(uri))
      throw std::runtime_error("DDS config " + uri + " does not exist");
    uri = "file://" + std::filesystem::absolute(uri).string();
  }
  config_ = uri;
  // Cyclone DDS reads its configuration from CYCLONEDDS_URI when the domain
  // is first created in the process. Set here, before any participant
  // exists, so that the default is the loopback-only file even when the
  // caller set nothing (and an explicit config wins over the environment).
  ::setenv("CYCLONEDDS_URI", uri.c_str(), 1);
  participant_ = check(dds_create_participant(domain, nullptr, nullptr), "dds_create_participant");
}

Participant::~Participant() {
  dds_delete(participant_);
}

} // namespace motiontrack::net
