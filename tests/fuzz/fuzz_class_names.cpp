// libFuzzer target: an object detector's class-name list (a model folder's
// coco.names). Input is read or refused with std::runtime_error naming
// file:line; every name read is 1 to 64 printable characters.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "pipeline/detect/object_detector.h"
#include "tests/fuzz/scratch_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const motiontrack::fuzz::ScratchFile file("motiontrack-fuzz-names", ".names");
  if (!file.write(data, size))
    return 0;
  const std::string& path = file.path();
  try {
    for (const std::string& name : motiontrack::read_class_names(path))
      for (const char c : name)
        if (name.size() > 64 || c < 0x20 || c == 0x7f)
          std::abort(); // a name the reader promised to refuse
  } catch (const std::runtime_error&) {
  }
  return 0;
}
