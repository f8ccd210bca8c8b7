// libFuzzer target: the server's YAML readers. The same input as a whole
// config, as one stream entry (an add-stream command's spec) and as the
// state file of the cameras added at runtime. Each must either be read or
// be refused with a ConfigError; anything else (another exception, a
// crash, a sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "server/config.h"
#include "server/runtime_streams.h"
#include "tests/fuzz/scratch_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    motiontrack::parse_config(text, "fuzz.yaml");
  } catch (const motiontrack::ConfigError&) {
  }
  try {
    motiontrack::parse_stream_entry(text, "add-stream", "/tmp");
  } catch (const motiontrack::ConfigError&) {
  }
  static const motiontrack::fuzz::ScratchFile state("fuzz-server-config", ".streams.yaml");
  std::ofstream(state.path(), std::ios::binary | std::ios::trunc) << text;
  try {
    const motiontrack::RuntimeStreams streams(state.path(), "/tmp");
    streams.apply({});
  } catch (const motiontrack::ConfigError&) {
  }
  return 0;
}
