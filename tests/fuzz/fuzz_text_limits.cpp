// libFuzzer target: the checks every stream id and label passes where it
// enters (net/limits.h). printable() must never let a control character
// through, and accepted text without a backslash must print as itself.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "net/limits.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::string out = motiontrack::net::printable(text, 1 << 20);
  for (const char c : out)
    if (motiontrack::net::is_control(static_cast<unsigned char>(c)))
      std::abort();
  if (motiontrack::net::text_problem(text, 1 << 20).empty() && text.find('\\') == text.npos &&
      out != text)
    std::abort();
  return 0;
}
