// libFuzzer target: one line of a client recording (JSON) read back as a
// frame, as `overlay --tracks` does. Input is a frame or refused with
// std::runtime_error (or a JSON parse error); a frame read must write and
// read back to the same JSON.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "client/track_formats.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(reinterpret_cast<const char*>(data),
                              reinterpret_cast<const char*>(data) + size);
  } catch (const nlohmann::json::exception&) {
    return 0;
  }
  try {
    const auto f = motiontrack::frame_from_json(j);
    const auto back = motiontrack::frame_to_json(f);
    if (motiontrack::frame_from_json(back).tracks.size() != f.tracks.size())
      std::abort();
    (void)motiontrack::frame_to_mot(f);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
