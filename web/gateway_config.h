// The web gateway's configuration (configs/web.yaml), mapped onto
// GatewayConfig one to one. load_gateway_config() refuses a bad file at
// start with file:line:col, the key path and what is wrong, as the server's
// config does; check_gateway_config() refuses a combination that would be
// unsafe (a non-loopback address without a token).
#pragma once

#include <stdexcept>
#include <string>

#include "net/net_types.h"
#include "pipeline/common/yaml_section.h"

namespace motiontrack::web {

// The strict reader's refusal (pipeline/common/yaml_section.h), as every
// config's.
using GatewayConfigError = ConfigError;

struct GatewayConfig {
  std::string file; // where it was read from ("" for the built-in defaults)
  // HTTP and WebSocket. Loopback unless told otherwise.
  std::string address = "127.0.0.1";
  int port = 8080; // 0: any free port (logged)
  // Control actions (POST, DELETE) need this token ("Authorization: Bearer
  // <token>") when require_token is true, which it always is when address
  // is not a loopback address.
  std::string token;
  bool require_token = false;
  std::string static_root; // the page's files; "": web/static of the source tree
  int max_viewers = 64;    // WebSocket clients at once; more are refused
  // Connections one client address may have served at once (requests and
  // viewers); past it, 503. The default leaves most of the gateway's
  // max_viewers + 256 workers to other addresses. 0: no limit (behind a
  // proxy every browser has the proxy's address).
  int max_connections_per_address = 96;
  int viewer_queue = 64; // track messages waiting per viewer (oldest dropped past it)
  double command_timeout_s = 3;
  double status_interval_s = 1; // stream statuses pushed to viewers this often
  // DDS: the domain and Cyclone DDS XML ("": CYCLONEDDS_URI, else the
  // loopback-only configs/cyclonedds-loopback.xml).
  std::string dds_config;
  int dds_domain = 0;
  // DDS Security (dds.security: dir, identity): off unless dir is given;
  // the gateway commands servers, so its identity is "gateway" (operator).
  net::DdsSecurity dds_security{"", "gateway"};
};

GatewayConfig load_gateway_config(const std::string& path);
GatewayConfig parse_gateway_config(const std::string& yaml_text, const std::string& name);

// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback_address(const std::string& address);
// Makes require_token true off loopback; throws when a token is required
// and none is set.
void check_gateway_config(GatewayConfig& config);

} // namespace motiontrack::web
