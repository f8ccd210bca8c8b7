// Where models and data come from: an explicit option first, then the
// environment (MOTIONTRACK_MODELS, MOTIONTRACK_DATA), then, for models, the
// repository's own models/ folder, then the workplace's ../shared folder
// next to the source tree. Returns "" when none exists.
#pragma once

#include <string>

namespace motiontrack {

// The folder holding nanotrack-v2/ and nanotrack-v3/.
std::string resolve_models_dir(const std::string& option = {});
// The folder holding sequences/ and multi/.
std::string resolve_data_dir(const std::string& option = {});

} // namespace motiontrack
