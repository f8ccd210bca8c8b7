#include "web/static_files.h"

#include <map>

namespace motiontrack::web {

namespace fs = std::filesystem;

StaticLookup find_static(const fs::path& root, const std::string& path) {
  StaticLookup r;
  if (path.empty() || path[0] != '/') {
    r.result = StaticLookup::BadPath;
    r.why = "path must start with '/'";
    return r;
  }
  if (path.find('\0') != std::string::npos || path.find('\\') != std::string::npos) {
    r.result = StaticLookup::BadPath;
    r.why = "NUL or backslash in path";
    return r;
  }
  std::string rel = path == "/" ? "index.html" : path.substr(1);
  size_t start = 0;
  while (start <= rel.size()) {
    const size_t end = std::min(rel.find('/', start), rel.size());
    const std::string seg = rel.substr(start, end - start);
    if (!seg.empty() && seg[0] == '.') {
      r.result = StaticLookup::BadPath;
      r.why = seg == ".." ? "'..' in path" : "hidden file or '.' segment in path";
      return r;
    }
    start = end + 1;
  }
  if (!rel.empty() && rel.back() == '/')
    rel += "index.html";
  std::error_code ec;
  const fs::path base = fs::canonical(root, ec);
  if (ec) {
    r.why = "static root " + root.string() + " not found";
    return r;
  }
  const fs::path file = fs::canonical(base / rel, ec);
  if (ec) {
    r.why = "no such file";
    return r;
  }
  // Inside the root, symlinks resolved: compare whole path components.
  auto b = base.begin();
  auto f = file.begin();
  for (; b != base.end(); ++b, ++f)
    if (f == file.end() || *b != *f) {
      r.result = StaticLookup::BadPath;
      r.why = "outside the static root";
      return r;
    }
  if (!fs::is_regular_file(file, ec)) {
    r.why = "not a file";
    return r;
  }
  r.result = StaticLookup::Ok;
  r.file = file;
  return r;
}

std::string content_type(const fs::path& file) {
  static const std::map<std::string, std::string> types = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".ico", "image/x-icon"},
      {".txt", "text/plain; charset=utf-8"},
  };
  const auto it = types.find(file.extension().string());
  return it == types.end() ? "" : it->second;
}

} // namespace motiontrack::web
