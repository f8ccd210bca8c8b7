// The tracker's parameters, each written once: its key in the YAML `tracker:`
// section (or its `kalman:` and `camera_motion:` maps), motiontrack-eval's
// option, its range and what it means. The server's config, the evaluator's
// --config and its command line read this table, and a test holds
// configs/default.yaml and docs/configuration.md to it, so a range or a
// meaning cannot differ between them.
#pragma once

#include <string>
#include <variant>
#include <vector>

#include "pipeline/common/yaml_section.h"
#include "pipeline/track/stream_tracker.h"

namespace motiontrack {

struct TrackerOption {
  using Field = std::variant<bool*, int*, double*>;
  const char* section; // "" for `tracker:` itself, else "kalman" or "camera_motion"
  const char* key;
  // motiontrack-eval's option in CLI11's spelling ("--x", or "--x,!--no-x" for
  // a switch); "" when the evaluator sets it otherwise (the variant switches).
  const char* flag;
  const char* help;
  double lo, hi; // a number's range; unused for a switch
  Field (*field)(TrackerParams&);

  bool is_switch() const;
  // "tracker.kalman.q_accel": the key as a config names it.
  std::string path() const;
};

const std::vector<TrackerOption>& tracker_options();

// The `tracker:` section onto `params`: `variant` first (it sets the MD, MP
// and ASR switches), then every key of the table, each checked for its type
// and range; an unknown key is refused.
void read_tracker_section(YamlSection section, TrackerParams& params);

// A value of `params` as the table shows it: true/false, or the number as
// the shortest text that reads back as the same value.
std::string option_value(const TrackerOption& option, TrackerParams params);

// The table as docs/configuration.md holds it (a test compares the two):
// key, default, range, the evaluator's option, meaning.
std::string tracker_options_markdown();

} // namespace motiontrack
