// The page's files: a request path mapped to a file under the static root,
// or refused. Pure functions (no HTTP), so the traversal rules are tested
// on their own as well as over HTTP.
#pragma once

#include <filesystem>
#include <string>

namespace motiontrack::web {

struct StaticLookup {
  enum Result { Ok, BadPath, NotFound } result = NotFound;
  std::filesystem::path file; // when Ok
  std::string why;            // when not
};

// path: the URL-decoded request path ("/", "/app.js"...), before any
// cleaning. Refused (BadPath) outright: no leading '/', a NUL or a
// backslash, a ".." or any segment starting with '.' (hidden files). The
// file must then be a regular file whose canonical path (symlinks
// resolved) is inside the canonical root. "/" is "/index.html".
StaticLookup find_static(const std::filesystem::path& root, const std::string& path);

// Content-Type by extension; "" for a type the gateway does not serve.
std::string content_type(const std::filesystem::path& file);

} // namespace motiontrack::web
