#include "web/gateway_config.h"

#include <arpa/inet.h>

#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "net/participant.h"
#include "pipeline/common/yaml_section.h"

namespace motiontrack::web {

GatewayConfig parse_gateway_config(const std::string& text, const std::string& name) {
  const YAML::Node root = read_yaml(text, name);
  GatewayConfig c;
  c.file = name;
  YamlSection top(root, "", name);
  {
    YamlSection w = top.section("web");
    w.get("address", c.address);
    w.get("port", c.port, 0, 65535);
    w.get("token", c.token);
    w.get("require_token", c.require_token);
    w.get("static_root", c.static_root);
    w.get("max_viewers", c.max_viewers, 1, 1000);
    w.get("max_connections_per_address", c.max_connections_per_address, 0, 100000);
    w.get("viewer_queue", c.viewer_queue, 1, 10000);
    w.get("command_timeout_s", c.command_timeout_s, 0.1, 60);
    w.get("status_interval_s", c.status_interval_s, 0.05, 3600);
    w.finish();
  }
  {
    YamlSection d = top.section("dds");
    d.get("config", c.dds_config);
    d.get("domain", c.dds_domain, 0, 232);
    {
      YamlSection sec = d.section("security");
      sec.get("dir", c.dds_security.dir);
      sec.get("identity", c.dds_security.identity);
      if (!c.dds_security.dir.empty()) {
        c.dds_security.dir = sec.path_beside_file(c.dds_security.dir);
        if (const std::string why = net::security_problem(c.dds_security); !why.empty())
          sec.fail(sec.child("dir"), "dir", why);
      }
      sec.finish();
    }
    d.finish();
  }
  top.finish();
  c.static_root = top.path_beside_file(c.static_root);
  if (c.dds_config.find('<') == std::string::npos) // not the XML itself
    c.dds_config = top.path_beside_file(c.dds_config);
  return c;
}

GatewayConfig load_gateway_config(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw GatewayConfigError(path + ": cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  return parse_gateway_config(text.str(), path);
}

bool is_loopback_address(const std::string& a) {
  if (a == "localhost" || a == "::1" || a == "[::1]")
    return true;
  in_addr v4{};
  if (inet_pton(AF_INET, a.c_str(), &v4) == 1)
    return (ntohl(v4.s_addr) >> 24) == 127;
  return false;
}

void check_gateway_config(GatewayConfig& c) {
  const std::string where = c.file.empty() ? std::string("web") : c.file;
  if (!is_loopback_address(c.address))
    c.require_token = true;
  if (c.require_token && c.token.empty())
    throw GatewayConfigError(where + ": web.token: required when web.address ('" + c.address +
                             "') is not a loopback address, or web.require_token is true");
  if (!c.token.empty() && c.token.size() < 16)
    throw GatewayConfigError(where + ": web.token: at least 16 characters (has " +
                             std::to_string(c.token.size()) + ")");
}

} // namespace motiontrack::web
