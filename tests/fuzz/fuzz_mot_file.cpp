// libFuzzer target: the MOTChallenge reader (ground truth, exported tracks,
// `watch --format mot` output). Input is read or refused with
// std::runtime_error naming file:line.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "pipeline/eval/sequence.h"
#include "tests/fuzz/scratch_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const motiontrack::fuzz::ScratchFile file("motiontrack-fuzz-mot", ".txt");
  if (!file.write(data, size))
    return 0;
  const std::string& path = file.path();
  try {
    for (const auto& r : motiontrack::eval::read_mot_file(path))
      (void)motiontrack::eval::mot_line(r.frame, r.id, r.box, r.confidence);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
