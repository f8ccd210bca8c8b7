// Helpers shared by the tests: where ../shared's models and data are, and a
// clear skip when they are absent.
#pragma once

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "pipeline/data_paths.h"
#include "pipeline/model_files.h"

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
