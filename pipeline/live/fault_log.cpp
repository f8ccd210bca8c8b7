#include "pipeline/live/fault_log.h"

#include <chrono>
#include <cstdio>

namespace motiontrack {

void FaultLog::set_reporter(Reporter r) {
  std::lock_guard lock(mu_);
  reporter_ = std::move(r);
}

void FaultLog::record(const std::string& where, const std::string& what) {
  const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now().time_since_epoch())
                          .count();
  uint64_t covered = 0;
  Reporter reporter;
  {
    std::lock_guard lock(mu_);
    Entry& e = entries_[where];
    ++e.count;
    ++e.unreported;
    if (e.count > 1 && now - e.last_report_ns < kReportInterval_ns)
      return;
    covered = e.unreported;
    e.unreported = 0;
    e.last_report_ns = now;
    reporter = reporter_;
  }
  // Outside the lock: a reporter that logs must not hold up other faults.
  if (reporter)
    reporter(where, what, covered);
  else
    std::fprintf(stderr, "fault in %s: %s (%llu since the last report)\n", where.c_str(),
                 what.c_str(), static_cast<unsigned long long>(covered));
}

std::map<std::string, uint64_t> FaultLog::counts() const {
  std::lock_guard lock(mu_);
  std::map<std::string, uint64_t> out;
  for (const auto& [where, e] : entries_)
    out[where] = e.count;
  return out;
}

} // namespace motiontrack
