// libFuzzer target: the web gateway's YAML config loader. Input loads or is
// refused with a GatewayConfigError; nothing else.
#include <cstddef>
#include <cstdint>
#include <string>

#include "web/gateway_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    motiontrack::web::parse_gateway_config(std::string(reinterpret_cast<const char*>(data), size),
                                           "fuzz.yaml");
  } catch (const motiontrack::web::GatewayConfigError&) {
  }
  return 0;
}
