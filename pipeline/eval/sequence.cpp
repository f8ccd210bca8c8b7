#include "pipeline/eval/sequence.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/scene/synthetic_scene.h"

namespace motiontrack::eval {
namespace fs = std::filesystem;

namespace {

std::vector<std::string> list_frames(const fs::path& dir) {
  std::vector<std::string> out;
  for (const fs::path& d : {dir, dir / "img"}) {
    if (!fs::is_directory(d))
      continue;
    for (const auto& e : fs::directory_iterator(d)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      if (e.is_regular_file() && (ext == ".jpg" || ext == ".jpeg" || ext == ".png"))
        out.push_back(e.path().string());
    }
    if (!out.empty())
      break;
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<double> parse_numbers(const std::string& line, const std::string& where) {
  std::vector<double> v;
  std::string field;
  std::stringstream ss(line);
  while (std::getline(ss, field, ',')) {
    size_t used = 0;
    double x = 0;
    try {
      x = std::stod(field, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < field.size() && std::isspace(static_cast<unsigned char>(field[used])))
      ++used;
    if (used == 0 || used != field.size() || !std::isfinite(x))
      throw std::runtime_error(where + ": malformed value '" + field + "' in line '" + line + "'");
    v.push_back(x);
  }
  return v;
}

// "NaN,NaN,NaN,NaN" (any case, spaces allowed): the row UAV123 and DTB70
// write for a frame where the target is out of view.
bool is_out_of_view(const std::string& line) {
  std::string compact;
  for (const char c : line)
    if (!std::isspace(static_cast<unsigned char>(c)))
      compact += char(std::tolower(static_cast<unsigned char>(c)));
  return compact == "nan,nan,nan,nan";
}

// Calls fn(numbers, "file:line", line) for every non-empty line of a
// comma-separated annotation file (an out-of-view row gives no numbers); a
// malformed value throws, naming the line.
template <typename Fn> void for_each_record(const fs::path& file, Fn&& fn) {
  std::ifstream in(file);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line == "\r")
      continue;
    const std::string where = file.string() + ":" + std::to_string(number);
    fn(is_out_of_view(line) ? std::vector<double>{} : parse_numbers(line, where), where, number);
  }
}

void check_box(const Box& b, cv::Size size, const std::string& where) {
  if (!b.valid())
    throw std::runtime_error(where + ": empty box (w=" + std::to_string(b.w) +
                             ", h=" + std::to_string(b.h) + ")");
  if (fraction_inside(b, size.width, size.height) <= 0)
    throw std::runtime_error(where + ": box lies outside the " + std::to_string(size.width) + "x" +
                             std::to_string(size.height) + " image");
}

} // namespace

void Sequence::preload(int stride) {
  decoded_.clear();
  decoded_.resize(frames.size());
  const size_t step = size_t(std::max(1, stride));
  for (size_t i = 0; i < frames.size(); i += step)
    decoded_[i] = load_frame(i);
}

cv::Mat Sequence::load_frame(size_t index) const {
  if (index < decoded_.size() && !decoded_[index].empty())
    return decoded_[index];
  cv::Mat img = cv::imread(frames.at(index), cv::IMREAD_COLOR);
  if (img.empty())
    throw std::runtime_error("cannot read frame " + frames[index]);
  if (img.size() != frame_size)
    throw std::runtime_error("frame " + frames[index] + " is " + std::to_string(img.cols) + "x" +
                             std::to_string(img.rows) + ", not the sequence's size");
  return img;
}

Sequence load_sequence(const std::string& dir_str) {
  const fs::path dir(dir_str);
  if (!fs::is_directory(dir))
    throw std::runtime_error(dir_str + ": not a folder");
  Sequence seq;
  seq.name = fs::path(dir).lexically_normal().filename().string();
  if (seq.name.empty())
    seq.name = fs::path(dir).lexically_normal().parent_path().filename();
  seq.frames = list_frames(dir);
  if (seq.frames.empty())
    throw std::runtime_error(dir_str + ": no .jpg or .png frames");
  {
    const cv::Mat first = cv::imread(seq.frames[0], cv::IMREAD_COLOR);
    if (first.empty())
      throw std::runtime_error("cannot read frame " + seq.frames[0]);
    seq.frame_size = first.size();
  }
  const size_t n = seq.frames.size();

  const fs::path single = dir / "groundtruth.txt";
  fs::path mot = dir / "gt.txt";
  if (!fs::exists(mot))
    mot = dir / "gt" / "gt.txt";
  if (fs::exists(single)) {
    std::vector<std::optional<Box>> boxes;
    for_each_record(single, [&](const std::vector<double>& v, const std::string& where, int) {
      if (v.empty()) { // "NaN,NaN,NaN,NaN": the target is out of view
        boxes.push_back(std::nullopt);
        return;
      }
      if (v.size() != 4)
        throw std::runtime_error(where + ": expected 4 numbers x,y,w,h, got " +
                                 std::to_string(v.size()));
      const Box b{v[0], v[1], v[2], v[3]};
      check_box(b, seq.frame_size, where);
      boxes.push_back(b);
    });
    if (boxes.size() != n)
      throw std::runtime_error(single.string() + ": " + std::to_string(boxes.size()) +
                               " boxes for " + std::to_string(n) + " frames");
    if (std::none_of(boxes.begin(), boxes.end(), [](const auto& b) { return b.has_value(); }))
      throw std::runtime_error(single.string() + ": the target is out of view on every frame");
    seq.truth[1] = std::move(boxes);
  } else if (fs::exists(mot)) {
    seq.multi_target = true;
    for (const MotRecord& r : read_mot_file(mot.string())) {
      const std::string where = mot.string() + ":" + std::to_string(r.line);
      if (size_t(r.frame) > n)
        throw std::runtime_error(where + ": frame " + std::to_string(r.frame) + " outside 1.." +
                                 std::to_string(n));
      if (r.confidence == 0)
        continue; // MOT: conf 0 marks an entry to ignore
      check_box(r.box, seq.frame_size, where);
      auto& track = seq.truth[r.id];
      track.resize(n);
      track[size_t(r.frame) - 1] = r.box;
    }
    if (seq.truth.empty())
      throw std::runtime_error(mot.string() + ": no targets");
  } else {
    throw std::runtime_error(dir_str + ": no groundtruth.txt (x,y,w,h per frame) or gt.txt (MOT)");
  }
  return seq;
}

std::vector<MotRecord> read_mot_file(const std::string& path) {
  if (!fs::is_regular_file(path))
    throw std::runtime_error(path + ": no such MOT file");
  std::vector<MotRecord> records;
  for_each_record(path, [&](const std::vector<double>& v, const std::string& where, int line) {
    if (v.size() < 6)
      throw std::runtime_error(where + ": expected frame,id,x,y,w,h[,conf,class,visibility]");
    if (v[0] < 1 || v[0] > 1e9 || v[1] < 0 || v[1] > 2e9)
      throw std::runtime_error(where + ": frame must be 1 or more and id 0 or more");
    MotRecord r;
    r.frame = int(v[0]);
    r.id = int(v[1]);
    r.box = {v[2], v[3], v[4], v[5]};
    r.confidence = v.size() >= 7 ? v[6] : 1.0;
    r.line = line;
    records.push_back(r);
  });
  return records;
}

std::string mot_line(int frame, int id, const Box& b, double confidence) {
  char line[160];
  std::snprintf(line, sizeof line, "%d,%d,%.3f,%.3f,%.3f,%.3f,%.4f,-1,-1,-1", frame, id, b.x, b.y,
                b.w, b.h, confidence);
  return line;
}

Sequence synthetic_sequence(const std::string& cache_dir, int targets, int frames, unsigned seed) {
  SyntheticSceneParams p;
  p.targets = targets;
  p.frames = frames;
  p.seed = seed;
  const SyntheticScene scene(p);
  fs::create_directories(cache_dir);
  Sequence seq;
  seq.name = "synthetic";
  seq.frame_size = {p.width, p.height};
  seq.multi_target = targets > 1;
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%08d.png", i + 1);
    const std::string file = (fs::path(cache_dir) / name).string();
    if (!fs::exists(file)) {
      // Written under a private name and renamed, so that a concurrent run
      // sharing the cache never reads a half-written frame.
      const std::string tmp = file + "." + std::to_string(::getpid()) + ".png";
      if (!cv::imwrite(tmp, scene.frame(i)))
        throw std::runtime_error("cannot write " + tmp);
      fs::rename(tmp, file);
    }
    seq.frames.push_back(file);
    const auto truth = scene.truth(i);
    for (int t = 0; t < targets; ++t) {
      auto& track = seq.truth[t + 1];
      track.resize(frames);
      track[i] = truth[t];
    }
  }
  return seq;
}

} // namespace motiontrack::eval
