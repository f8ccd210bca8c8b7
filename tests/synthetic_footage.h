// Footage the tests make themselves, so that every behaviour test runs on a
// fresh clone: the built-in synthetic scene (textured targets under a
// shaking, panning camera, exact ground truth) written as a folder in the
// developer sequences' format. Tests that also have a real clip run on it
// too when ../shared (or MOTIONTRACK_DATA) provides one; the real variant
// is then listed as a test of its own, and not listed at all without it.
#pragma once

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/scene/synthetic_scene.h"
#include "tests/test_support.h"

namespace motiontrack::test {

constexpr const char* kSynthetic = "synthetic";

// Removes, when the process ends, the footage folders it wrote.
struct FootageCleanup {
  std::vector<std::filesystem::path> dirs;
  ~FootageCleanup() {
    std::error_code ec;
    for (const auto& d : dirs)
      std::filesystem::remove_all(d, ec);
  }
};
inline FootageCleanup& footage_cleanup() {
  static FootageCleanup c;
  return c;
}

// A folder of 00000001.jpg, ... (JPEG, what the RTSP test server reads) and
// groundtruth.txt (one target: x,y,w,h per line) or gt.txt (several, MOT
// lines frame,id,x,y,w,h,1,-1,-1,-1). Written once per process and
// parameter set under the temporary folder, and removed at exit.
inline std::string synthetic_footage(int targets, int frames, unsigned seed = 7,
                                     double target_speed = 5.0) {
  namespace fs = std::filesystem;
  const fs::path dir =
      motiontrack::test::scratch_dir() /
      ("motiontrack-footage-" + std::to_string(::getpid()) + "-" + std::to_string(targets) + "x" +
       std::to_string(frames) + "-s" + std::to_string(seed));
  if (fs::exists(dir / "done"))
    return dir.string();
  fs::create_directories(dir);
  footage_cleanup().dirs.push_back(dir);
  SyntheticSceneParams p;
  p.targets = targets;
  p.frames = frames;
  p.seed = seed;
  p.target_speed = target_speed;
  const SyntheticScene scene(p);
  std::ofstream gt(dir / (targets == 1 ? "groundtruth.txt" : "gt.txt"));
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%08d.jpg", i + 1);
    if (!cv::imwrite((dir / name).string(), scene.frame(i), {cv::IMWRITE_JPEG_QUALITY, 95}))
      return {};
    const auto truth = scene.truth(i);
    for (int t = 0; t < targets; ++t) {
      const Box& b = truth[size_t(t)];
      if (targets == 1)
        gt << b.x << ',' << b.y << ',' << b.w << ',' << b.h << '\n';
      else
        gt << i + 1 << ',' << t + 1 << ',' << b.x << ',' << b.y << ',' << b.w << ',' << b.h
           << ",1,-1,-1,-1\n";
    }
  }
  gt.close();
  std::ofstream(dir / "done") << "ok\n";
  return dir.string();
}

// The footage names a behaviour test runs on: "synthetic", and the real
// clip when it is there.
inline std::vector<std::string> footage_with(const std::string& real_clip) {
  std::vector<std::string> names{kSynthetic};
  if (!sequence_dir(real_clip).empty())
    names.push_back(real_clip);
  return names;
}

// The folder of a footage name: synthetic_footage(targets, frames) for
// "synthetic", else the real clip's folder.
inline std::string footage_dir(const std::string& name, int targets = 1, int frames = 60,
                               double target_speed = 5.0) {
  return name == kSynthetic ? synthetic_footage(targets, frames, 7, target_speed)
                            : sequence_dir(name);
}

// A gtest name for a footage name ("davis_drift-chicane" → "davis_drift_chicane").
inline std::string footage_test_name(const std::string& name) {
  std::string s = name;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)))
      c = '_';
  return s;
}

} // namespace motiontrack::test

// Instantiates a TEST_P suite over footage names: those of footage_with(a
// real clip), or any list (MT_FOOTAGE_SUITE_OF).
#define MT_FOOTAGE_SUITE_OF(suite, names)                                                          \
  INSTANTIATE_TEST_SUITE_P(Footage, suite, ::testing::ValuesIn(names),                             \
                           [](const ::testing::TestParamInfo<std::string>& info) {                 \
                             return motiontrack::test::footage_test_name(info.param);              \
                           })
#define MT_FOOTAGE_SUITE(suite, real_clip)                                                         \
  MT_FOOTAGE_SUITE_OF(suite, motiontrack::test::footage_with(real_clip))
