// Helpers shared by the tests: where ../shared's models and data are, and a
// clear skip when they are absent.
#pragma once

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "pipeline/data_paths.h"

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
  return std::filesystem::exists(p / "head.onnx") ? p.string() : std::string{};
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
