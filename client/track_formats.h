// The client's output formats: JSON lines (one object per frame, masks
// included, what `watch --out` records and `overlay --tracks` replays) and
// MOTChallenge lines (frame,id,x,y,w,h,conf,-1,-1,-1, what TrackEval and
// py-motmetrics read as tracker output).
#pragma once

#include <cstdio>
#include <istream>
#include <string>

#include <nlohmann/json.hpp>

#include "net/net_types.h"

namespace motiontrack {

nlohmann::json frame_to_json(const net::FrameData& f);

// The inverse of frame_to_json. Throws std::runtime_error naming the field
// that is missing or of the wrong type.
net::FrameData frame_from_json(const nlohmann::json& j);

// One MOT line per track that is tracking or coasting (a lost track has no
// box to score), frame = frame_seq + 1 (MOT frames are 1-based).
std::string frame_to_mot(const net::FrameData& f);

// Reads a recording (JSON lines) frame by frame. A line longer than
// kMaxLineBytes, or one that is not a frame, throws naming file:line.
class RecordingReader {
public:
  static constexpr size_t kMaxLineBytes = 16u << 20;
  explicit RecordingReader(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;
  // The next frame of `stream` (every stream when empty); false at the end.
  bool next(net::FrameData& out, const std::string& stream = {});

private:
  std::string path_;
  std::FILE* file_;
  int line_ = 0;
};

} // namespace motiontrack
