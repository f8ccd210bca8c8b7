// Helpers shared by the tests: where ../shared's models and data are, and a
// clear skip when they are absent.
#pragma once

#include <stdlib.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "pipeline/common/data_paths.h"
#include "pipeline/detect/model_files.h"

namespace motiontrack::test {

inline std::string sequence_dir(const std::string& name) {
  const std::string data = resolve_data_dir();
  if (data.empty())
    return {};
  const auto p = std::filesystem::path(data) / "sequences" / name;
  return std::filesystem::is_directory(p) ? p.string() : std::string{};
}

inline std::string model_dir(const std::string& name) {
  const std::string models = resolve_models_dir();
  if (models.empty())
    return {};
  const auto p = std::filesystem::path(models) / name;
  return has_nanotrack_model(p) ? p.string() : std::string{};
}

// Where a test process writes its files: a folder of its own under the
// system's temporary folder, removed when the process ends with every test
// passed, kept (and named on stderr) when one failed, for reading. Every
// test's scratch files go here, so that a run of the suite leaves nothing
// behind.
inline const std::filesystem::path& scratch_dir() {
  struct Cleanup : testing::Environment {
    explicit Cleanup(std::filesystem::path d) : dir(std::move(d)) {}
    void TearDown() override {
      if (testing::UnitTest::GetInstance()->Passed()) {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
      } else {
        std::fprintf(stderr, "the failed test's files are kept in %s\n", dir.c_str());
      }
    }
    std::filesystem::path dir;
  };
  static const std::filesystem::path dir = [] {
    std::string pattern = std::filesystem::temp_directory_path() / "motiontrack-test-XXXXXX";
    if (!::mkdtemp(pattern.data()))
      throw std::runtime_error("cannot make a scratch folder " + pattern);
    testing::AddGlobalTestEnvironment(new Cleanup(pattern));
    return std::filesystem::path(pattern);
  }();
  // Made again after a passing round of --gtest_repeat removed it.
  std::filesystem::create_directories(dir);
  return dir;
}

// A path in this process's scratch folder.
inline std::string scratch(const std::string& name) {
  return (scratch_dir() / name).string();
}

// Polls pred every 10 ms until it holds (true) or seconds pass (false).
template <typename Pred> bool wait_for(Pred pred, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!pred()) {
    if (std::chrono::steady_clock::now() > until)
      return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

} // namespace motiontrack::test

#define MT_REQUIRE_DATA(var, name)                                                                 \
  const std::string var = motiontrack::test::sequence_dir(name);                                   \
  if (var.empty())                                                                                 \
  GTEST_SKIP() << "sequence '" << name << "' not found: set MOTIONTRACK_DATA or provide "          \
               << "../shared/data/sequences"

#define MT_REQUIRE_MODEL(var, name)                                                                \
  const std::string var = motiontrack::test::model_dir(name);                                      \
  if (var.empty())                                                                                 \
  GTEST_SKIP() << "model '" << name << "' not found: set MOTIONTRACK_MODELS or provide "           \
               << "../shared/models"
