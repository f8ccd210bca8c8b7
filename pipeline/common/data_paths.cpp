#include "pipeline/common/data_paths.h"

#include <cstdlib>
#include <filesystem>

#ifndef MOTIONTRACK_SOURCE_DIR
#define MOTIONTRACK_SOURCE_DIR "."
#endif

namespace motiontrack {
namespace {

namespace fs = std::filesystem;

std::string resolve(const std::string& option, const char* env, const char* shared_sub,
                    const char* own_sub = nullptr) {
  if (!option.empty())
    return option; // an explicit choice is kept even if wrong: callers report it
  if (const char* v = std::getenv(env); v && *v)
    return v;
  std::error_code ec;
  if (own_sub) {
    const fs::path own = fs::path(MOTIONTRACK_SOURCE_DIR) / own_sub;
    if (fs::is_directory(own, ec))
      return fs::weakly_canonical(own, ec).string();
  }
  const fs::path shared = fs::path(MOTIONTRACK_SOURCE_DIR) / ".." / "shared" / shared_sub;
  if (fs::is_directory(shared, ec))
    return fs::weakly_canonical(shared, ec).string();
  return {};
}

} // namespace

std::string resolve_models_dir(const std::string& option) {
  return resolve(option, "MOTIONTRACK_MODELS", "models", "models");
}

std::string resolve_data_dir(const std::string& option) {
  return resolve(option, "MOTIONTRACK_DATA", "data");
}

} // namespace motiontrack
