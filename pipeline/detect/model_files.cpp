#include "pipeline/detect/model_files.h"

#include <fstream>
#include <iterator>
#include <stdexcept>
#include <system_error>

#include "pipeline/detect/onnx/clip_rewrite.h"

namespace motiontrack {

namespace fs = std::filesystem;

fs::path nanotrack_head_file(const fs::path& dir) {
  std::error_code ec;
  for (const char* name : {"head.onnx", "upstream-head.onnx"})
    if (fs::is_regular_file(dir / name, ec))
      return dir / name;
  return {};
}

bool has_nanotrack_model(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "backbone.onnx", ec) && !nanotrack_head_file(dir).empty();
}

std::string read_model_file(const fs::path& file) {
  std::error_code ec;
  const auto size = fs::file_size(file, ec);
  if (ec)
    throw std::runtime_error("model file " + file.string() + ": " + ec.message());
  if (size > kMaxModelFileBytes)
    throw std::runtime_error("model file " + file.string() + " is " + std::to_string(size >> 20) +
                             " MiB, more than the " + std::to_string(kMaxModelFileBytes >> 20) +
                             " MiB accepted");
  std::ifstream in(file, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof())
    throw std::runtime_error("model file " + file.string() + ": read error");
  return bytes;
}

std::string read_onnx_for_opencv(const fs::path& file) {
  const std::string bytes = read_model_file(file);
  try {
    return rewrite_clip_as_attributes(bytes).model;
  } catch (const OnnxRewriteError& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
}

} // namespace motiontrack
