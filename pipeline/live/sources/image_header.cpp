#include "pipeline/live/sources/image_header.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <memory>
#include <vector>

namespace motiontrack::live {
namespace {

uint32_t big_endian(const uint8_t* p, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i)
    v = (v << 8) | p[i];
  return v;
}

int32_t little_endian32(const uint8_t* p) {
  return int32_t(uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 |
                 uint32_t(p[3]) << 24);
}

std::optional<cv::Size> sized(int64_t w, int64_t h) {
  if (w <= 0 || h <= 0 || w > INT32_MAX || h > INT32_MAX)
    return std::nullopt;
  return cv::Size(int(w), int(h));
}

std::optional<cv::Size> png(const uint8_t* d, size_t n) {
  // Signature, then the IHDR chunk: length, "IHDR", width, height.
  if (n < 24 || d[12] != 'I' || d[13] != 'H' || d[14] != 'D' || d[15] != 'R')
    return std::nullopt;
  return sized(big_endian(d + 16, 4), big_endian(d + 20, 4));
}

std::optional<cv::Size> jpeg(const uint8_t* d, size_t n) {
  // Segments after SOI: FF marker, 2-byte length (markers without one are
  // skipped), until a start-of-frame, which holds height then width.
  size_t i = 2;
  while (i + 4 <= n) {
    if (d[i] != 0xFF) {
      ++i;
      continue;
    }
    const uint8_t marker = d[i + 1];
    if (marker == 0xFF) { // fill byte
      ++i;
      continue;
    }
    if (marker == 0x01 || marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7)) {
      i += 2;
      continue;
    }
    if (marker == 0xD9 || marker == 0xDA) // end of image, or entropy-coded data: no frame header
      return std::nullopt;
    const size_t length = big_endian(d + i + 2, 2);
    if (length < 2)
      return std::nullopt;
    const bool sof =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      if (i + 9 > n)
        return std::nullopt;
      return sized(big_endian(d + i + 7, 2), big_endian(d + i + 5, 2));
    }
    i += 2 + length;
  }
  return std::nullopt;
}

std::optional<cv::Size> bmp(const uint8_t* d, size_t n) {
  if (n < 26)
    return std::nullopt;
  const int64_t w = little_endian32(d + 18), h = little_endian32(d + 22);
  return sized(w, h < 0 ? -h : h); // a negative height: rows stored top-down
}

std::optional<cv::Size> pnm(const uint8_t* d, size_t n) {
  // "P1".."P6", then width and height as decimal text, comments (#...) and
  // white space between them.
  size_t i = 2;
  int64_t v[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    for (;;) {
      while (i < n && std::isspace(d[i]))
        ++i;
      if (i < n && d[i] == '#') {
        while (i < n && d[i] != '\n')
          ++i;
        continue;
      }
      break;
    }
    int digits = 0;
    while (i < n && std::isdigit(d[i]) && digits < 10)
      v[k] = v[k] * 10 + (d[i++] - '0'), ++digits;
    if (digits == 0 || (i < n && std::isdigit(d[i])))
      return std::nullopt;
  }
  return sized(v[0], v[1]);
}

} // namespace

std::optional<cv::Size> image_header_size(const uint8_t* data, size_t size) {
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (size >= 8 && std::equal(kPng, kPng + 8, data))
    return png(data, size);
  if (size >= 3 && data[0] == 0xFF && data[1] == 0xD8 && data[2] == 0xFF)
    return jpeg(data, size);
  if (size >= 2 && data[0] == 'B' && data[1] == 'M')
    return bmp(data, size);
  if (size >= 2 && data[0] == 'P' && data[1] >= '1' && data[1] <= '6')
    return pnm(data, size);
  return std::nullopt;
}

std::optional<cv::Size> image_file_header_size(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!f)
    return std::nullopt;
  std::vector<uint8_t> head(kImageHeaderBytes);
  const size_t n = std::fread(head.data(), 1, head.size(), f.get());
  return image_header_size(head.data(), n);
}

} // namespace motiontrack::live
