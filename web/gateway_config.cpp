#include "web/gateway_config.h"

#include <arpa/inet.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "net/limits.h"
#include "net/participant.h"

namespace motiontrack::web {

namespace {

// Reads one YAML map; every key read is remembered, and done() refuses the
// rest, so a misspelt key is an error, not a silent default.
class MapReader {
public:
  MapReader(const YAML::Node& node, std::string path, std::string file)
      : node_(node), path_(std::move(path)), file_(std::move(file)) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      throw error(node_, path_, "expected a map");
    // yaml-cpp keeps both of two equal keys and lookups find the first: a
    // repeated key would lose its second value without a word. Refused.
    if (node_ && node_.IsMap()) {
      std::map<std::string, int> first_line;
      for (const auto& kv : node_) {
        const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : "?";
        if (const auto [it, fresh] = first_line.emplace(k, kv.first.Mark().line + 1); !fresh)
          throw error(kv.first, path_.empty() ? k : path_ + "." + k,
                      "duplicate key (first at line " + std::to_string(it->second) + ")");
      }
    }
  }

  GatewayConfigError error(const YAML::Node& at, const std::string& key,
                           const std::string& msg) const {
    std::ostringstream where;
    where << file_;
    if (at.Mark().line >= 0)
      where << ':' << at.Mark().line + 1 << ':' << at.Mark().column + 1;
    where << ": " << key << ": " << msg;
    return GatewayConfigError(where.str());
  }

  YAML::Node at(const std::string& key) {
    seen_.insert(key);
    if (!node_ || !node_.IsMap())
      return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& map = node_;
    return map[key];
  }
  std::string path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  MapReader map(const std::string& key) { return MapReader(at(key), path(key), file_); }

  void read(const std::string& key, std::string& out) {
    const YAML::Node n = at(key);
    if (!n)
      return;
    if (!n.IsScalar())
      throw error(n, path(key), "expected a string");
    out = n.Scalar();
  }
  void read(const std::string& key, bool& out) {
    const YAML::Node n = at(key);
    if (!n)
      return;
    try {
      out = n.as<bool>();
    } catch (const YAML::Exception&) {
      throw error(n, path(key), "expected true or false, found '" + n.Scalar() + "'");
    }
  }
  template <typename Number> void read(const std::string& key, Number& out, double lo, double hi) {
    const YAML::Node n = at(key);
    if (!n)
      return;
    double v = 0;
    try {
      v = std::is_integral_v<Number> ? double(n.as<long long>()) : n.as<double>();
    } catch (const YAML::Exception&) {
      throw error(n, path(key),
                  std::string("expected ") +
                      (std::is_integral_v<Number> ? "an integer" : "a number") + ", found '" +
                      (n.IsScalar() ? n.Scalar() : "a collection") + "'");
    }
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream m;
      m << n.Scalar() << " is out of range [" << lo << ", " << hi << "]";
      throw error(n, path(key), m.str());
    }
    out = Number(v);
  }

  void done() const {
    if (!node_ || !node_.IsMap())
      return;
    for (const auto& kv : node_)
      if (!seen_.count(kv.first.Scalar())) {
        std::string known;
        for (const auto& k : seen_)
          known += (known.empty() ? "" : ", ") + k;
        throw error(kv.first, path(kv.first.Scalar()), "unknown key (known here: " + known + ")");
      }
  }

private:
  YAML::Node node_;
  std::string path_, file_;
  std::set<std::string> seen_;
};

} // namespace

GatewayConfig parse_gateway_config(const std::string& text, const std::string& name) {
  // A second document would be ignored without a word: refused instead.
  if (net::holds_a_second_yaml_document(text))
    throw GatewayConfigError(name + ": holds more than one YAML document (a second after ---); "
                                    "one is allowed");
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw GatewayConfigError(name + ":" + std::to_string(e.mark.line + 1) + ":" +
                             std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  GatewayConfig c;
  c.file = name;
  MapReader top(root, "", name);
  {
    MapReader w = top.map("web");
    w.read("address", c.address);
    w.read("port", c.port, 0, 65535);
    w.read("token", c.token);
    w.read("require_token", c.require_token);
    w.read("static_root", c.static_root);
    w.read("max_viewers", c.max_viewers, 1, 1000);
    w.read("max_connections_per_address", c.max_connections_per_address, 0, 100000);
    w.read("viewer_queue", c.viewer_queue, 1, 10000);
    w.read("command_timeout_s", c.command_timeout_s, 0.1, 60);
    w.read("status_interval_s", c.status_interval_s, 0.05, 3600);
    w.done();
  }
  {
    MapReader d = top.map("dds");
    d.read("config", c.dds_config);
    d.read("domain", c.dds_domain, 0, 232);
    {
      MapReader sec = d.map("security");
      sec.read("dir", c.dds_security.dir);
      sec.read("identity", c.dds_security.identity);
      if (!c.dds_security.dir.empty()) {
        namespace fs = std::filesystem;
        auto& dir = c.dds_security.dir;
        if (fs::path(dir).is_relative())
          dir = (fs::path(name).parent_path() / dir).string();
        if (const std::string why = net::security_problem(c.dds_security); !why.empty())
          throw sec.error(sec.at("dir"), "dds.security.dir", why);
      }
      sec.done();
    }
    d.done();
  }
  top.done();
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(name).parent_path();
  if (!c.static_root.empty() && fs::path(c.static_root).is_relative())
    c.static_root = (dir / c.static_root).string();
  if (!c.dds_config.empty() && c.dds_config.find('<') == std::string::npos &&
      fs::path(c.dds_config).is_relative())
    c.dds_config = (dir / c.dds_config).string();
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
