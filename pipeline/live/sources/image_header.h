// The width and height an image file declares, read from its header
// without decoding it: a folder source refuses an image whose header claims
// more pixels than a camera frame has before the decoder allocates them.
// Pure function of the bytes; knows PNG, JPEG, BMP and binary or text PPM/PGM.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace motiontrack::live {

// The declared size, or nullopt where the bytes are none of the formats
// above or their header is cut short or malformed (the decoder then has
// its say). Reads at most `size` bytes of `data`.
std::optional<cv::Size> image_header_size(const uint8_t* data, size_t size);

// The same for a file: its first kImageHeaderBytes bytes.
constexpr size_t kImageHeaderBytes = 256 * 1024; // JPEG metadata may precede the frame header
std::optional<cv::Size> image_file_header_size(const std::string& path);

} // namespace motiontrack::live
