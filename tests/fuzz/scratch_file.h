// A file a fuzz target rewrites for each input (for readers that take a
// path): one per fuzzing process, removed when the process exits normally
// (kept after a crash, beside the crash's input).
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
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
  // The file's whole content replaced by these bytes; false when it cannot
  // be written (the input is then skipped).
  bool write(const uint8_t* data, size_t size) const {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f)
      return false;
    const bool written = std::fwrite(data, 1, size, f) == size;
    return std::fclose(f) == 0 && written;
  }

private:
  std::string path_;
};

} // namespace motiontrack::fuzz
