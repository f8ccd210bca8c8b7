#include "pipeline/track/tracker_options.h"

#include <charconv>
#include <sstream>

namespace motiontrack {

namespace {

constexpr double kBig = 1e9; // no bound beyond what a double holds exactly

// The member `m` of TrackerParams as a table entry's field.
#define MEMBER(m) [](TrackerParams& p) -> TrackerOption::Field { return &p.m; }

const std::vector<TrackerOption> kOptions = {
    // The paper's three parts (set by `variant`, or one by one in a config).
    {"", "decouple", "", "MD: camera-motion decoupling", 0, 0, MEMBER(decouple)},
    {"", "predict", "", "MP: the Kalman prediction places the search", 0, 0, MEMBER(predict)},
    {"", "adaptive_region", "", "ASR: the search region grows with the predicted speed", 0, 0,
     MEMBER(adaptive_region)},
    {"", "reference_interval", "--reference-interval", "n: frames per reference slice", 1, 10000,
     MEMBER(reference_interval)},
    {"", "theta_d", "--theta-d", "θd: Kalman update only above this confidence", 0, 1,
     MEMBER(theta_d)},
    {"", "theta_v", "--theta-v", "θv: speed (px/processed frame) where k = 2", 0, 10000,
     MEMBER(region.theta_v)},
    {"", "region_sigmas", "--region-sigmas", "ASR half-width in predicted-centre std devs", 0, 100,
     MEMBER(region_sigmas)},
    {"", "min_window_scale", "--min-window-scale",
     "ASR window never narrower than this fraction of the standard one", 0, 10,
     MEMBER(min_window_scale)},
    {"", "max_crop_growth", "--max-crop-growth", "ASR may widen the crop up to this factor", 1, 8,
     MEMBER(max_crop_growth)},
    // Mixing the prediction with "stays put".
    {"", "mix_static", "--mix-static,!--no-mix-static",
     "mix the prediction with 'stays put in the image', by recent error", 0, 0, MEMBER(mix_static)},
    {"", "mix_memory", "--mix-memory", "weight of the newest error in the mixing's running mean",
     1e-3, 1, MEMBER(mix_memory)},
    {"", "mix_power", "--mix-power", "hypothesis weight 1/error^power (1: inverse variance)", 0, 16,
     MEMBER(mix_power)},
    // The size prior.
    {"", "predict_scale", "--predict-scale,!--no-predict-scale",
     "with MP, grow the size prior at the target's recent growth rate", 0, 0,
     MEMBER(predict_scale)},
    {"", "scale_alpha", "--scale-alpha", "scale filter: side gain", 0, 1, MEMBER(scale_alpha)},
    {"", "scale_beta", "--scale-beta", "scale filter: growth-rate gain", 0, 1, MEMBER(scale_beta)},
    {"", "max_growth", "--max-growth",
     "scale filter: the growth rate's bound, log side per frame interval", 0, 2,
     MEMBER(max_growth)},
    {"", "predict_size", "--predict-size,!--no-predict-size",
     "size prior from the Kalman state through H (default: the last output's size)", 0, 0,
     MEMBER(predict_size)},
    // Other targets, a second search.
    {"", "avoid_other_targets", "--avoid-others,!--no-avoid-others",
     "with MP, a candidate inside another target's prediction is discounted", 0, 0,
     MEMBER(avoid_other_targets)},
    {"", "second_search", "--second-search,!--no-second-search",
     "where the planned search strays from the last output, run the plain one too", 0, 0,
     MEMBER(second_search)},
    {"", "second_search_gap", "--second-search-gap",
     "second search when the search centre is this many target sides from the last output", 0, 100,
     MEMBER(second_search_gap)},
    {"", "second_search_overlap", "--second-search-overlap",
     "the second search's answer counts as another object below this overlap", 0, 1,
     MEMBER(second_search_overlap)},
    {"", "predict_min_shift", "--predict-min-shift",
     "the search follows the prediction only beyond this many target sides", 0, 100,
     MEMBER(predict_min_shift)},
    // Lost and found, merging, giving up.
    {"", "lost_and_found", "--lost-and-found,!--no-lost-and-found",
     "a coasting target is searched for wider, then across the frame", 0, 0,
     MEMBER(lost_and_found)},
    {"", "lost_crop_growth", "--lost-crop-growth",
     "lost and found: the wider search's crop, × the standard one", 1, 4, MEMBER(lost_crop_growth)},
    {"", "lost_scan_after", "--lost-scan-after",
     "lost and found: frames of coasting before the frame is scanned", 0, kBig,
     MEMBER(lost_scan_after)},
    {"", "lost_scan_tiles", "--lost-scan-tiles",
     "lost and found: standard crops of the frame scanned per frame", 0, 64,
     MEMBER(lost_scan_tiles)},
    {"", "reacquire_score", "--reacquire-score",
     "lost and found: a found answer must score above this", 0, 1, MEMBER(reacquire_score)},
    {"", "output_posterior", "--output-posterior,!--output-detection",
     "output the Kalman posterior instead of the detection", 0, 0, MEMBER(output_posterior)},
    {"", "lost_after", "--lost-after", "frames of coasting after which a track is lost", 0, kBig,
     MEMBER(lost_after)},
    {"", "merge_overlap", "--merge-overlap",
     "two tracks on one object: the overlap of their outputs", 0, 1, MEMBER(merge_overlap)},
    {"", "merge_after", "--merge-after",
     "two tracks on one object: frames of overlap before the younger is lost (0: never)", 0, kBig,
     MEMBER(merge_after)},
    // The Kalman filter.
    {"kalman", "q_accel", "--q-accel", "Kalman Q: acceleration std (× target scale)", 1e-6, 100,
     MEMBER(kalman.q_accel)},
    {"kalman", "q_size", "--q-size", "Kalman Q: size random-walk std (× side)", 1e-6, 100,
     MEMBER(kalman.q_size)},
    {"kalman", "r_pos", "--r-pos", "Kalman R: centre std (× target scale)", 1e-6, 100,
     MEMBER(kalman.r_pos)},
    {"kalman", "r_size", "--r-size", "Kalman R: size std (× side)", 1e-6, 100,
     MEMBER(kalman.r_size)},
    {"kalman", "init_vel", "--init-vel", "Kalman: initial velocity std (× target scale)", 1e-6, 100,
     MEMBER(kalman.init_vel)},
    {"kalman", "velocity_damping", "--velocity-damping",
     "Kalman: velocity kept per frame interval (1 = constant velocity)", 1e-3, 1,
     MEMBER(kalman.velocity_damping)},
    // Camera motion.
    {"camera_motion", "work_width", "--motion-width", "camera motion: working image width", 32,
     4096, MEMBER(motion.work_width)},
    {"camera_motion", "use_features", "--motion-features,!--no-motion-features",
     "camera motion: use ORB matches", 0, 0, MEMBER(motion.use_features)},
    {"camera_motion", "use_flow", "--motion-flow,!--no-motion-flow",
     "camera motion: use LK flow vectors", 0, 0, MEMBER(motion.use_flow)},
    {"camera_motion", "orb_features", "--orb-features", "camera motion: ORB keypoints per frame", 8,
     100000, MEMBER(motion.orb_features)},
    {"camera_motion", "orb_levels", "--orb-levels", "camera motion: ORB pyramid levels", 1, 8,
     MEMBER(motion.orb_levels)},
    {"camera_motion", "match_ratio", "--match-ratio",
     "camera motion: Lowe's ratio test on the ORB matches' Hamming distances", 0.01, 1,
     MEMBER(motion.match_ratio)},
    {"camera_motion", "flow_corners", "--flow-corners",
     "camera motion: the reference's corners followed by LK", 8, 100000,
     MEMBER(motion.flow_corners)},
    {"camera_motion", "flow_levels", "--flow-levels", "camera motion: LK pyramid levels", 1, 8,
     MEMBER(motion.flow_levels)},
    {"camera_motion", "corner_level", "--corner-level",
     "camera motion: the pyramid level of the reference's corners (0: the work image)", 0, 3,
     MEMBER(motion.corner_level)},
    {"camera_motion", "ransac_threshold", "--ransac-threshold",
     "camera motion: the robust fit's reprojection error, work-image pixels", 0.01, 100,
     MEMBER(motion.ransac_threshold)},
    {"camera_motion", "lo_ransac", "--lo-ransac,!--rho",
     "camera motion: robust fit by LO-RANSAC (OpenCV's USAC) or by RHO (default)", 0, 0,
     MEMBER(motion.lo_ransac)},
    {"camera_motion", "refit_rounds", "--refit-rounds",
     "camera motion: rounds of refitting H on the flow vectors its refit explains", 0, 10,
     MEMBER(motion.refit_rounds)},
    {"camera_motion", "min_correspondences", "--min-correspondences",
     "camera motion: fewer correspondences and decoupling is not applied", 4, 100000,
     MEMBER(motion.min_correspondences)},
    {"camera_motion", "max_outlier_ratio", "--max-outlier-ratio",
     "camera motion: RANSAC outlier ratio above which H is not applied", 0, 1,
     MEMBER(motion.max_outlier_ratio)},
    {"camera_motion", "box_margin", "--box-margin",
     "camera motion: target boxes, left out of the background, grow by this fraction per side", 0,
     5, MEMBER(motion.box_margin)},
    {"camera_motion", "static_ratio", "--static-ratio",
     "camera motion: H = I when the identity explains this fraction of H's inliers (0: never)", 0,
     1, MEMBER(motion.static_ratio)},
    {"camera_motion", "features_on_demand", "--features-on-demand,!--features-every-frame",
     "camera motion: ORB only when LK alone does not fit, or on every frame (default)", 0, 0,
     MEMBER(motion.features_on_demand)},
    {"camera_motion", "exact_area", "--exact-area,!--halving-downscale",
     "camera motion: downscale with one INTER_AREA resize, or by halvings (default)", 0, 0,
     MEMBER(motion.exact_area)},
};

#undef MEMBER

void read_option(YamlSection& s, const TrackerOption& o, TrackerParams& params) {
  std::visit(
      [&](auto* value) {
        using T = std::remove_pointer_t<decltype(value)>;
        if constexpr (std::is_same_v<T, bool>)
          s.get(o.key, *value);
        else
          s.get(o.key, *value, o.lo, o.hi);
      },
      o.field(params));
}

} // namespace

bool TrackerOption::is_switch() const {
  TrackerParams probe;
  return std::holds_alternative<bool*>(field(probe));
}

std::string TrackerOption::path() const {
  return std::string("tracker.") + (*section ? std::string(section) + "." : "") + key;
}

const std::vector<TrackerOption>& tracker_options() {
  return kOptions;
}

void read_tracker_section(YamlSection section, TrackerParams& params) {
  std::string variant = "full";
  section.get("variant", variant,
              {"baseline", "asr", "md", "md+asr", "mp", "md+mp", "mp+asr", "full"});
  params = TrackerParams::variant(variant, params);
  const auto read_options_of = [&](YamlSection& s, const std::string& name) {
    for (const TrackerOption& o : kOptions)
      if (o.section == name)
        read_option(s, o, params);
  };
  read_options_of(section, "");
  for (const char* name : {"kalman", "camera_motion"}) {
    YamlSection s = section.section(name);
    read_options_of(s, name);
    s.finish();
  }
  section.finish();
}

std::string option_value(const TrackerOption& option, TrackerParams params) {
  return std::visit(
      [](auto* value) -> std::string {
        using T = std::remove_pointer_t<decltype(value)>;
        if constexpr (std::is_same_v<T, bool>) {
          return *value ? "true" : "false";
        } else {
          char text[32];
          const auto end = std::to_chars(text, text + sizeof text, double(*value)).ptr;
          return std::string(text, end);
        }
      },
      option.field(params));
}

std::string tracker_options_markdown() {
  const TrackerParams defaults;
  std::ostringstream md;
  md << "| key | default | range | motiontrack-eval | meaning |\n|---|---|---|---|---|\n";
  for (const TrackerOption& o : kOptions) {
    md << "| `" << o.path() << "` | " << option_value(o, defaults) << " | ";
    if (o.is_switch())
      md << "true, false";
    else
      md << "[" << o.lo << ", " << o.hi << "]";
    const std::string flag = o.flag;
    md << " | " << (flag.empty() ? "(by `variant`)" : "`" + flag.substr(0, flag.find(',')) + "`")
       << " | " << o.help << " |\n";
  }
  return md.str();
}

} // namespace motiontrack
