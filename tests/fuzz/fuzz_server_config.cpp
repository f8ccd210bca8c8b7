// libFuzzer target: the server's YAML config loader. Any input must either
// load or be refused with a ConfigError; anything else (another exception,
// a crash, a sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    motiontrack::parse_config(std::string(reinterpret_cast<const char*>(data), size), "fuzz.yaml");
  } catch (const motiontrack::ConfigError&) {
  }
  return 0;
}
