// A file a fuzz target rewrites for each input (for readers that take a
// path): one per fuzzing process, removed when the process exits normally
// (kept after a crash, beside the crash's input).
#pragma once

#include <unistd.h>

#include <cstdio>
#include <string>

namespace motiontrack::fuzz {

class ScratchFile {
public:
  ScratchFile(const std::string& stem, const std::string& suffix)
      : path_("/tmp/" + stem + "-" + std::to_string(::getpid()) + suffix) {}
  ~ScratchFile() { std::remove(path_.c_str()); }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  const std::string& path() const { return path_; }

private:
  std::string path_;
};

} // namespace motiontrack::fuzz
