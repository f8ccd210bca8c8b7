#include "pipeline/common/yaml_section.h"

#include <filesystem>

namespace motiontrack {

bool holds_a_second_yaml_document(std::string_view text) {
  bool content = false, ended = false;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    const std::string_view line = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view{} : text.substr(end + 1);
    const auto marker = [&](std::string_view m) {
      return line.substr(0, 3) == m &&
             (line.size() == 3 || line[3] == ' ' || line[3] == '\t' || line[3] == '\r');
    };
    const size_t first = line.find_first_not_of(" \t\r");
    const bool blank = first == std::string_view::npos || line[first] == '#';
    if (marker("---")) {
      if (content || ended)
        return true;
      const size_t rest = line.find_first_not_of(" \t\r", 3);
      content = rest != std::string_view::npos && line[rest] != '#'; // "--- value"
      continue;
    }
    if (marker("...")) {
      ended = true;
      continue;
    }
    if (blank || line[0] == '%') // a comment, a blank line, a directive
      continue;
    if (ended)
      return true;
    content = true;
  }
  return false;
}

std::string yaml_where(const std::string& file, const YAML::Mark& m) {
  if (m.line < 0)
    return file;
  return file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}

std::string yaml_show(const YAML::Node& n) {
  if (n.IsScalar())
    return "'" + n.Scalar() + "'";
  if (n.IsSequence())
    return "a list";
  if (n.IsMap())
    return "a map";
  return "null";
}

std::string yaml_key_shown(const std::string& key) {
  static constexpr size_t kMaxShown = 64;
  std::string out;
  for (const unsigned char c : key) {
    if (out.size() >= kMaxShown)
      return out + "...";
    if (c >= 0x20 && c < 0x7f) {
      out += char(c);
    } else {
      static constexpr char kHex[] = "0123456789abcdef";
      out += {'\\', 'x', kHex[c >> 4], kHex[c & 15]};
    }
  }
  return out;
}

YAML::Node read_yaml(const std::string& text, const std::string& name) {
  // A second document would be ignored without a word: refused instead.
  if (holds_a_second_yaml_document(text))
    throw ConfigError(name + ": holds more than one YAML document (a second after ---); one is "
                             "read, so one is allowed");
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(yaml_where(name, e.mark) + ": not valid YAML: " + e.msg);
  }
}

std::string YamlSection::path_beside_file(const std::string& path) const {
  namespace fs = std::filesystem;
  if (path.empty() || fs::path(path).is_absolute())
    return path;
  return (fs::path(file_).parent_path() / path).string();
}

} // namespace motiontrack
