// The files of a NanoTrack model folder. The repository ships upstream's
// files unchanged (models/): backbone.onnx and upstream-head.onnx. A folder
// may instead hold a head already converted for OpenCV 4.6 (head.onnx, as
// ../shared has); that one is preferred when both are there.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace motiontrack {

// Model files larger than this are refused before they are read.
constexpr std::uintmax_t kMaxModelFileBytes = 256ull << 20;

// The head file of a model folder, or "" when it has none.
std::filesystem::path nanotrack_head_file(const std::filesystem::path& dir);

// True when the folder holds a backbone and a head.
bool has_nanotrack_model(const std::filesystem::path& dir);

// The bytes of a model file, bounded by kMaxModelFileBytes. Throws
// std::runtime_error naming the file.
std::string read_model_file(const std::filesystem::path& file);

// The bytes of an ONNX file ready for OpenCV 4.6's importer: read (bounded by
// kMaxModelFileBytes) and with Clip nodes in the attribute form. Throws
// std::runtime_error naming the file.
std::string read_onnx_for_opencv(const std::filesystem::path& file);

} // namespace motiontrack
