// The table of the tracker's parameters (pipeline/track/tracker_options.h)
// against what is written from it: the shipped config shows every key at its
// default, the reference page holds the table as the program prints it, and
// a config is read through it with the range and the key named.
#include <fstream>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "pipeline/track/tracker_options.h"

namespace motiontrack {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

const std::string kSource = MOTIONTRACK_SOURCE_DIR;

TrackerParams read_tracker(const std::string& yaml) {
  TrackerParams p;
  YamlSection top(read_yaml(yaml, "t.yaml"), "", "t.yaml");
  read_tracker_section(top.section("tracker"), p);
  return p;
}

std::string refusal(const std::string& yaml) {
  try {
    read_tracker(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(TrackerOptions, EachKeyAndEachOptionIsWrittenOnce) {
  std::set<std::string> paths, flags;
  for (const TrackerOption& o : tracker_options()) {
    EXPECT_TRUE(paths.insert(o.path()).second) << o.path();
    if (*o.flag)
      EXPECT_TRUE(flags.insert(o.flag).second) << o.flag;
    if (!o.is_switch())
      EXPECT_LT(o.lo, o.hi) << o.path();
    EXPECT_GT(std::string(o.help).size(), 10u) << o.path();
  }
}

// configs/default.yaml documents every key at its default (the variant
// switches aside: `variant: full` sets them).
TEST(TrackerOptions, TheShippedConfigShowsEveryKeyAtItsDefault) {
  const std::string text = read_file(kSource + "/configs/default.yaml");
  const YAML::Node root = read_yaml(text, "default.yaml");
  const TrackerParams shipped = read_tracker(text), defaults;
  for (const TrackerOption& o : tracker_options()) {
    if (!*o.flag)
      continue;
    const YAML::Node section = *o.section ? root["tracker"][o.section] : root["tracker"];
    EXPECT_TRUE(section[o.key].IsDefined()) << o.path() << " is not in configs/default.yaml";
    EXPECT_EQ(option_value(o, shipped), option_value(o, defaults)) << o.path();
  }
}

TEST(TrackerOptions, TheReferencePageHoldsTheTableAsTheProgramPrintsIt) {
  const std::string page = read_file(kSource + "/docs/configuration.md");
  const std::string begin = "<!-- tracker-options:begin -->\n",
                    end = "<!-- tracker-options:end -->";
  const size_t a = page.find(begin), b = page.find(end);
  ASSERT_NE(a, std::string::npos) << "docs/configuration.md has no " << begin;
  ASSERT_NE(b, std::string::npos);
  EXPECT_EQ(page.substr(a + begin.size(), b - a - begin.size()), tracker_options_markdown())
      << "regenerate it with: build/tools/motiontrack-eval --print-parameters";
}

TEST(TrackerOptions, AConfigIsReadThroughTheTableWithTheKeyAndRangeNamed) {
  const TrackerParams p =
      read_tracker("tracker:\n  theta_d: 0.5\n  kalman:\n    q_accel: 0.2\n  camera_motion:\n"
                   "    work_width: 320\n    use_flow: false\n");
  EXPECT_DOUBLE_EQ(p.theta_d, 0.5);
  EXPECT_DOUBLE_EQ(p.kalman.q_accel, 0.2);
  EXPECT_EQ(p.motion.work_width, 320);
  EXPECT_FALSE(p.motion.use_flow);
  EXPECT_EQ(refusal("tracker:\n  theta_d: 1.5\n"),
            "t.yaml:2:12: tracker.theta_d: 1.5 is out of range [0, 1]");
  EXPECT_EQ(refusal("tracker:\n  kalman:\n    q_acel: 1\n"),
            "t.yaml:3:5: tracker.kalman.q_acel: unknown key (known here: init_vel, q_accel, "
            "q_size, r_pos, r_size, velocity_damping)");
  EXPECT_EQ(refusal("tracker:\n  camera_motion:\n    work_width: 12.5\n"),
            "t.yaml:3:17: tracker.camera_motion.work_width: expected an integer, found '12.5'");
  // A variant sets the paper's three switches; a key beside it overrides.
  const TrackerParams b = read_tracker("tracker:\n  variant: baseline\n  predict: true\n");
  EXPECT_FALSE(b.decouple);
  EXPECT_TRUE(b.predict);
  EXPECT_FALSE(b.adaptive_region);
}

// A key from outside goes into the refusal printable.
TEST(TrackerOptions, AnUnknownKeyIsShownPrintable) {
  EXPECT_EQ(refusal("tracker:\n  \"a\\e[2Jb\": 1\n"),
            "t.yaml:2:3: tracker.a\\x1b[2Jb: unknown key (known here: adaptive_region, "
            "avoid_other_targets, camera_motion, decouple, kalman, lost_after, lost_and_found, "
            "lost_crop_growth, lost_scan_after, lost_scan_tiles, max_crop_growth, max_growth, "
            "merge_after, merge_overlap, min_window_scale, mix_memory, mix_power, mix_static, "
            "output_posterior, predict, predict_min_shift, predict_scale, predict_size, "
            "reacquire_score, reference_interval, region_sigmas, scale_alpha, scale_beta, "
            "second_search, second_search_gap, second_search_overlap, theta_d, theta_v, "
            "variant)");
}

} // namespace
} // namespace motiontrack
