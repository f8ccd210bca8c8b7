// Bounds on what reaches MotionTrack from outside (config, DDS commands,
// the web gateway's WebSocket), in one place, each with its reason. Every
// entry point checks against these and refuses, naming the bound.
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>

namespace motiontrack::net {

// A stream id keys every sample and names a DDS topic of its own
// (motiontrack/Preview/<escaped id>); Cyclone DDS fails or crashes on
// topic names of tens of KiB. 128 characters is far more than any camera
// name needs.
constexpr size_t kMaxStreamIdLength = 128;

// Streams one browser viewer may subscribe to at once: each costs a DDS
// reader in the gateway. A server has 16 streams by default (64 at most
// through pipeline.max_streams would be unusual); 64 leaves room for
// several servers.
constexpr size_t kMaxViewerStreams = 64;

// A target's label is a class or a name shown on an overlay next to the
// box; 64 bytes hold any of those, and bound what a command can make every
// FrameTracks sample carry.
constexpr size_t kMaxLabelLength = 64;

// A server's name (server.name) addresses add-stream commands and is in
// every reply; a host name is at most 64 bytes.
constexpr size_t kMaxServerNameLength = 64;

// The stream entry an add-stream command carries (YAML): a config entry
// with every key given is under 2 KiB; 8 KiB bounds what the YAML parser
// and the state file are given per command.
constexpr size_t kMaxStreamSpecLength = 8192;
// A stream's uri (a path or rtsp://...): it is logged and shown to every
// client, so it obeys the rules of ids and labels (no control characters).
constexpr size_t kMaxUriLength = 4096;

// The byte length of the UTF-8 sequence that starts text[i], or 0 when it
// is not one.
inline size_t utf8_sequence_length(std::string_view text, size_t i) {
  const auto b = static_cast<unsigned char>(text[i]);
  const size_t n = b < 0x80           ? 1
                   : (b >> 5) == 0x6  ? 2
                   : (b >> 4) == 0xe  ? 3
                   : (b >> 3) == 0x1e ? 4
                                      : 0;
  if (n == 0 || i + n > text.size())
    return 0;
  for (size_t k = 1; k < n; ++k)
    if ((static_cast<unsigned char>(text[i + k]) >> 6) != 0x2)
      return 0;
  return n;
}

inline bool is_control(unsigned char b) {
  return b < 0x20 || b == 0x7f;
}

// Why `text` cannot be a stream id or a label, or "" when it can: longer
// than max_bytes, a control character (a newline or ESC would forge log
// lines and break overlays) other than those in `allowed_controls`, or
// bytes that are not UTF-8.
inline std::string text_problem(std::string_view text, size_t max_bytes,
                                std::string_view allowed_controls = {}) {
  if (text.size() > max_bytes)
    return "is " + std::to_string(text.size()) + " bytes long, more than the " +
           std::to_string(max_bytes) + " allowed";
  for (size_t i = 0; i < text.size();) {
    const size_t n = utf8_sequence_length(text, i);
    if (n == 0)
      return "is not UTF-8 (byte " + std::to_string(i) + ")";
    if (n == 1 && is_control(static_cast<unsigned char>(text[i])) &&
        allowed_controls.find(text[i]) == std::string_view::npos)
      return "holds a control character (byte " + std::to_string(i) + ")";
    i += n;
  }
  return {};
}

// Why `text` cannot be an add-stream entry (YAML, so newlines and tabs are
// allowed), or "" when it can.
inline std::string spec_problem(std::string_view text) {
  return text_problem(text, kMaxStreamSpecLength, "\n\t");
}

// `text` made safe for a log line or an error message: control characters
// and bytes that are not UTF-8 written \xNN, and cut after max_bytes.
inline std::string printable(std::string_view text, size_t max_bytes = 80) {
  std::string out;
  size_t i = 0;
  for (; i < text.size() && out.size() < max_bytes;) {
    const size_t n = utf8_sequence_length(text, i);
    const auto b = static_cast<unsigned char>(text[i]);
    if (n == 0 || (n == 1 && (is_control(b) || b == '\\'))) {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\x%02x", b);
      out += esc;
      ++i;
    } else {
      out.append(text.substr(i, n));
      i += n;
    }
  }
  if (i < text.size())
    out += "... (" + std::to_string(text.size()) + " bytes)";
  return out;
}

} // namespace motiontrack::net
