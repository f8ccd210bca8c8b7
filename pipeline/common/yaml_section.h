// The strict YAML reader of every configuration (the server's, its
// runtime streams', the gateway's, the evaluator's --config): one document,
// no repeated key, no unknown key, each value checked for its type and
// range, and every refusal naming the file, the line, the column and the key
// path, e.g.
//   configs/x.yaml:12:14: tracker.theta_d: 1.5 is out of range [0, 1]
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace motiontrack {

class ConfigError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

// Whether YAML text holds a second document: a "---" marker after content,
// or content after a "..." end marker. Read from the lines, since a
// document marker can only stand at the start of a line; not by parsing
// every document (yaml-cpp 0.7's LoadAll loops for ever on some inputs).
bool holds_a_second_yaml_document(std::string_view text);

// YAML text as one document; ConfigError naming `name` (and the line) when it
// is not valid YAML or holds a second document.
YAML::Node read_yaml(const std::string& text, const std::string& name);

// "file:line:column" of a node (the file alone when the node has no place).
std::string yaml_where(const std::string& file, const YAML::Mark& m);
// A node as a refusal shows it: 'scalar', a list, a map or null.
std::string yaml_show(const YAML::Node& n);
// A key as a refusal shows it: printable ASCII, any other byte as \xNN, at
// most 64 characters (a key is text from outside, and goes to the log).
std::string yaml_key_shown(const std::string& key);

// One YAML map being read into a params struct: each get() names a key it
// knows; finish() refuses any key no get() asked for. Every refusal is a
// ConfigError naming the file, line, column and key path.
class YamlSection {
public:
  YamlSection(const YAML::Node& node, std::string path, std::string file)
      : node_(node), path_(std::move(path)), file_(std::move(file)) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      fail(node_, "expected a map, found " + yaml_show(node_));
    // yaml-cpp keeps both of two equal keys and lookups find the first, so
    // a repeated key would silently lose its second value: refused.
    if (node_ && node_.IsMap()) {
      std::map<std::string, YAML::Mark> seen;
      for (const auto& kv : node_) {
        const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : yaml_show(kv.first);
        const auto [it, fresh] = seen.emplace(k, kv.first.Mark());
        if (!fresh)
          throw ConfigError(yaml_where(file_, kv.first.Mark()) + ": " +
                            key_path(yaml_key_shown(k)) + ": duplicate key (first at line " +
                            std::to_string(it->second.line + 1) + ")");
      }
    }
  }

  [[noreturn]] void fail(const YAML::Node& at, const std::string& key,
                         const std::string& msg) const {
    throw ConfigError(yaml_where(file_, at.Mark()) + ": " + key_path(key) + ": " + msg);
  }
  [[noreturn]] void fail(const YAML::Node& at, const std::string& msg) const {
    throw ConfigError(yaml_where(file_, at.Mark()) + ": " +
                      (path_.empty() ? "(top level)" : path_) + ": " + msg);
  }

  std::string key_path(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }

  YAML::Node child(const std::string& key) {
    known_.insert(key);
    if (!node_ || !node_.IsMap())
      return YAML::Node(YAML::NodeType::Undefined); // YAML::Node() would be a defined null
    // Through a const node: a non-const operator[] would add the key.
    const YAML::Node& map = node_;
    return map[key];
  }

  YamlSection section(const std::string& key) {
    return YamlSection(child(key), key_path(key), file_);
  }

  void get(const std::string& key, bool& out) {
    const YAML::Node n = child(key);
    if (!n)
      return;
    try {
      out = n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(n, key, "expected true or false, found " + yaml_show(n));
    }
  }

  void get(const std::string& key, std::string& out) {
    const YAML::Node n = child(key);
    if (!n)
      return;
    if (!n.IsScalar())
      fail(n, key, "expected a string, found " + yaml_show(n));
    out = n.Scalar();
  }

  void get(const std::string& key, std::string& out, const std::vector<std::string>& allowed) {
    get(key, out);
    if (std::find(allowed.begin(), allowed.end(), out) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed)
        list += (list.empty() ? "" : ", ") + a;
      fail(child(key), key, "'" + out + "' is not one of " + list);
    }
  }

  template <typename Number> void get(const std::string& key, Number& out, double lo, double hi) {
    const YAML::Node n = child(key);
    if (!n)
      return;
    double v = 0;
    try {
      if (!n.IsScalar())
        throw YAML::Exception(n.Mark(), "");
      if constexpr (std::is_integral_v<Number>) {
        const long long i = n.as<long long>();
        v = double(i);
      } else {
        v = n.as<double>();
      }
    } catch (const YAML::Exception&) {
      fail(n, key,
           std::string("expected ") + (std::is_integral_v<Number> ? "an integer" : "a number") +
               ", found " + yaml_show(n));
    }
    if (!std::isfinite(v) || v < lo || v > hi) {
      std::ostringstream m;
      m << n.Scalar() << " is out of range [" << lo << ", " << hi << "]";
      fail(n, key, m.str());
    }
    out = Number(v);
  }

  // Every key present was read.
  void finish() const {
    if (!node_ || !node_.IsMap())
      return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.Scalar();
      if (!known_.count(k)) {
        std::string list;
        for (const auto& a : known_)
          list += (list.empty() ? "" : ", ") + a;
        throw ConfigError(yaml_where(file_, kv.first.Mark()) + ": " + key_path(yaml_key_shown(k)) +
                          ": unknown key (known here: " + list + ")");
      }
    }
  }

  const YAML::Node& node() const { return node_; }
  const std::string& path() const { return path_; }
  const std::string& file() const { return file_; }
  // A path the config names: as given when empty or absolute, else taken
  // from the config file's folder (as a user reading the file would).
  std::string path_beside_file(const std::string& path) const;

private:
  YAML::Node node_;
  std::string path_;
  std::string file_;
  std::set<std::string> known_;
};

} // namespace motiontrack
