// Faults contained where they happen. A sink, a detector call or a mask
// that throws is counted by where it happened ("sink dds", "detector",
// "mask", ...), reported the first time and then at most once per
// kReportInterval with the count since, and the frame goes on: a broken
// sink or a bad crop must not stop the other sinks or streams.
// Thread-safe; faults are rare, so a mutex is fine.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>

namespace motiontrack {

class FaultLog {
public:
  // where, what (the exception's text), and how many faults of `where` this
  // report covers (1 for the first, then those since the last report).
  using Reporter =
      std::function<void(const std::string& where, const std::string& what, uint64_t covered)>;
  static constexpr int64_t kReportInterval_ns = 10'000'000'000; // 10 s

  // The default reporter writes to stderr; the server routes it to its log.
  void set_reporter(Reporter r);
  void record(const std::string& where, const std::string& what);
  // Every fault so far, by where it happened.
  std::map<std::string, uint64_t> counts() const;

private:
  struct Entry {
    uint64_t count = 0, unreported = 0;
    int64_t last_report_ns = 0;
  };
  mutable std::mutex mu_;
  std::map<std::string, Entry> entries_;
  Reporter reporter_;
};

} // namespace motiontrack
