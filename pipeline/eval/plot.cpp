#include "pipeline/eval/plot.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace motiontrack::eval {

void write_error_plot(const std::string& file, const std::string& title,
                      const std::vector<TracePoint>& trace) {
  const int W = 900, H = 420, left = 60, right = 20, top = 40, bottom = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double ymax = 1, fmin = 0, fmax = 1;
  if (!trace.empty()) {
    fmin = trace.front().frame, fmax = std::max(fmin + 1, double(trace.back().frame));
    for (const auto& p : trace)
      ymax = std::max({ymax, p.pos_err, p.pos_err_zero_velocity});
  }
  ymax = std::ceil(ymax / 10) * 10;
  const auto X = [&](double f) { return left + (f - fmin) / (fmax - fmin) * (W - left - right); };
  const auto Y = [&](double e) { return H - bottom - e / ymax * (H - top - bottom); };
  const cv::Scalar axis(60, 60, 60), grid(225, 225, 225);
  for (int i = 0; i <= 5; ++i) {
    const double e = ymax * i / 5;
    cv::line(img, {left, int(Y(e))}, {W - right, int(Y(e))}, grid);
    cv::putText(img, std::to_string(int(e)), {8, int(Y(e)) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                axis);
  }
  cv::rectangle(img, {left, top}, {W - right, H - bottom}, axis);
  const auto series = [&](auto get, cv::Scalar colour) {
    for (size_t i = 1; i < trace.size(); ++i)
      cv::line(img, {int(X(trace[i - 1].frame)), int(Y(get(trace[i - 1])))},
               {int(X(trace[i].frame)), int(Y(get(trace[i])))}, colour, 2, cv::LINE_AA);
  };
  series([](const TracePoint& p) { return p.pos_err_zero_velocity; }, cv::Scalar(40, 40, 220));
  series([](const TracePoint& p) { return p.pos_err; }, cv::Scalar(200, 110, 20));
  cv::putText(img, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, axis, 1, cv::LINE_AA);
  cv::putText(img, "frame", {W / 2, H - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, axis);
  cv::putText(img, "predicted-centre error (px):  blue = motion model,  red = zero velocity",
              {left, H - 30}, cv::FONT_HERSHEY_SIMPLEX, 0.45, axis, 1, cv::LINE_AA);
  if (!cv::imwrite(file, img))
    throw std::runtime_error("cannot write plot " + file);
}

void write_capacity_plot(const std::string& file, const std::string& title,
                         const std::vector<CapacitySeries>& series) {
  const int W = 900, H = 520, left = 70, right = 170, top = 40, bottom = 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double xmax = 1, ymax = 1;
  for (const auto& s : series)
    for (const auto& p : s.points)
      xmax = std::max(xmax, double(p.streams)),
      ymax = std::max(ymax, double(p.streams * p.per_stream));
  xmax = std::ceil(xmax / 2) * 2;
  ymax = std::ceil(ymax / 10) * 10;
  const auto X = [&](double x) { return int(left + x / xmax * (W - left - right)); };
  const auto Y = [&](double y) { return int(H - bottom - y / ymax * (H - top - bottom)); };
  const cv::Scalar axis(60, 60, 60), grid(225, 225, 225);
  for (int i = 0; i <= 5; ++i) {
    const double y = ymax * i / 5;
    cv::line(img, {left, Y(y)}, {W - right, Y(y)}, grid);
    cv::putText(img, std::to_string(int(y)), {left - 40, Y(y) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                axis, 1, cv::LINE_AA);
  }
  for (int x = 0; x <= int(xmax); x += std::max(1, int(xmax) / 8)) {
    cv::line(img, {X(x), top}, {X(x), H - bottom}, grid);
    cv::putText(img, std::to_string(x), {X(x) - 5, H - bottom + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                axis, 1, cv::LINE_AA);
  }
  cv::rectangle(img, {left, top}, {W - right, H - bottom}, axis);
  const cv::Scalar colours[] = {{200, 110, 20}, {40, 40, 220},  {40, 160, 40},
                                {160, 40, 160}, {20, 160, 200}, {100, 100, 100}};
  for (size_t k = 0; k < series.size(); ++k) {
    const cv::Scalar c = colours[k % std::size(colours)];
    const auto& pts = series[k].points;
    const auto at = [&](const CapacityPoint& p) {
      return cv::Point(X(p.streams), Y(p.streams * p.per_stream));
    };
    for (size_t i = 0; i < pts.size(); ++i) {
      cv::circle(img, at(pts[i]), 4, c, cv::FILLED, cv::LINE_AA);
      cv::putText(img, "x" + std::to_string(pts[i].per_stream), at(pts[i]) + cv::Point(6, -6),
                  cv::FONT_HERSHEY_SIMPLEX, 0.4, c, 1, cv::LINE_AA);
      if (i > 0)
        cv::line(img, at(pts[i - 1]), at(pts[i]), c, 2, cv::LINE_AA);
    }
    const int ly = top + 20 + int(k) * 22;
    cv::line(img, {W - right + 15, ly - 4}, {W - right + 40, ly - 4}, c, 2, cv::LINE_AA);
    cv::putText(img, series[k].name, {W - right + 48, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.45, axis, 1,
                cv::LINE_AA);
  }
  cv::putText(img, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, axis, 1, cv::LINE_AA);
  cv::putText(img, "streams (25 fps each) in real time;  xM: M targets a stream",
              {left + 100, H - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, axis, 1, cv::LINE_AA);
  cv::putText(img, "targets", {8, top - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.5, axis, 1, cv::LINE_AA);
  if (!cv::imwrite(file, img))
    throw std::runtime_error("cannot write plot " + file);
}

} // namespace motiontrack::eval
