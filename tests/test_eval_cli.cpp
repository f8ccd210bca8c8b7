// motiontrack-eval end to end: the built-in synthetic job and a folder of
// footage (synthetic, and a real sequence when present), through the real
// binary, checking its JSON.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "pipeline/eval/sequence.h"
#include "pipeline/track/tracker_options.h"
#include "tests/synthetic_footage.h"
#include "tests/test_support.h"

namespace motiontrack {
namespace {

namespace fs = std::filesystem;

int run(const std::string& args) {
  const std::string cmd = std::string(MOTIONTRACK_EVAL_BIN) + " " + args + " -q > /dev/null 2>&1";
  return std::system(cmd.c_str());
}

// What the binary printed (stdout and stderr) and its exit status.
std::pair<std::string, int> output_of(const std::string& args) {
  const std::string cmd = std::string(MOTIONTRACK_EVAL_BIN) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  for (size_t n; p && (n = std::fread(buf, 1, sizeof buf, p)) > 0;)
    out.append(buf, n);
  const int status = p ? ::pclose(p) : -1;
  return {out, status};
}

nlohmann::json read_json(const fs::path& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

TEST(EvalCli, SyntheticDefaultNeedsNoFiles) {
  const fs::path out = motiontrack::test::scratch_dir() / "motiontrack-eval-synthetic.json";
  ASSERT_EQ(
      run("--detector ncc --synthetic-frames 40 --variants baseline,full --json " + out.string()),
      0);
  const auto j = read_json(out);
  EXPECT_EQ(j["detector"], "ncc");
  EXPECT_EQ(j["stride"], 1);
  for (const char* v : {"baseline", "full"}) {
    const auto& s = j["variants"][v]["summary"];
    EXPECT_EQ(s["frames"], 3 * 40) << v; // three targets
    EXPECT_GE(s["accuracy"].get<double>(), 0.0);
    EXPECT_TRUE(j["variants"][v]["sequences"].contains("synthetic/id1"));
  }
}

// A folder of footage with peers and a plot: the synthetic scene's 40
// frames, and davis_drift-chicane (52) when present.
class EvalCliOn : public ::testing::TestWithParam<std::string> {};
TEST_P(EvalCliOn, FolderWithPeersAndPlot) {
  const std::string dir = test::footage_dir(GetParam(), 1, 40);
  const eval::Sequence seq = eval::load_sequence(dir);
  const std::string name = test::footage_test_name(GetParam());
  const fs::path out = motiontrack::test::scratch_dir() / ("motiontrack-eval-" + name + ".json");
  const fs::path png = motiontrack::test::scratch_dir() / ("motiontrack-eval-" + name + ".png");
  fs::remove(png);
  ASSERT_EQ(run(dir + " --detector ncc --stride 2 --variants baseline,full,kcf --json " +
                out.string() + " --plot " + png.string()),
            0);
  const auto j = read_json(out);
  EXPECT_EQ(j["stride"], 2);
  EXPECT_EQ(j["variants"]["kcf"]["summary"]["frames"], int(seq.frames.size()) / 2);
  EXPECT_TRUE(j["variants"]["full"]["sequences"].contains(seq.name));
  EXPECT_GT(fs::file_size(png), 1000u);
  fs::remove(out);
  fs::remove(png);
}
MT_FOOTAGE_SUITE(EvalCliOn, "davis_drift-chicane");

TEST(EvalCli, ExportMotWritesTracksAndTruthThatReadBack) {
  const std::string dir = test::synthetic_footage(3, 30);
  const eval::Sequence seq = eval::load_sequence(dir);
  const fs::path out =
      motiontrack::test::scratch_dir() / ("motiontrack-mot-" + std::to_string(getpid()));
  ASSERT_EQ(run(dir + " --detector ncc --variants baseline,full --export-mot " + out.string()), 0);
  // The truth reads back exactly (to the printed precision).
  const auto gt = eval::read_mot_file((out / "gt" / (seq.name + ".txt")).string());
  ASSERT_EQ(gt.size(), 3u * 30u);
  for (const eval::MotRecord& r : gt) {
    const Box& t = *seq.truth.at(r.id)[size_t(r.frame) - 1];
    EXPECT_NEAR(r.box.x, t.x, 1e-3);
    EXPECT_NEAR(r.box.w, t.w, 1e-3);
  }
  for (const char* v : {"baseline", "full"}) {
    const auto tracks = eval::read_mot_file((out / v / (seq.name + ".txt")).string());
    ASSERT_FALSE(tracks.empty()) << v;
    double sum = 0;
    for (const eval::MotRecord& r : tracks) {
      ASSERT_TRUE(seq.truth.count(r.id)) << "ids are the ground truth's first-frame ids";
      ASSERT_GE(r.frame, 1);
      ASSERT_LE(r.frame, 30);
      sum += iou(r.box, *seq.truth.at(r.id)[size_t(r.frame) - 1]);
    }
    EXPECT_GT(sum / double(tracks.size()), 0.5) << v << ": the boxes follow the targets";
  }
  fs::remove_all(out);
  EXPECT_NE(run(dir + " --detector ncc --variants kcf --export-mot " + out.string()), 0);
}

// --mot scores the one-pass tracks as a multi-object tracker; --score-mot
// scores files: the ground truth against itself is perfect on every
// figure, and the exported tracks give what --mot gave for them.
TEST(EvalCli, MotScoresTheOnePassTracksAndFilesAlike) {
  const std::string dir = test::synthetic_footage(3, 30);
  const eval::Sequence seq = eval::load_sequence(dir);
  const fs::path scratch = motiontrack::test::scratch_dir();
  const fs::path json = scratch / "mot.json", exported = scratch / "mot-export";
  ASSERT_EQ(run(dir + " --detector ncc --variants full --mot --json " + json.string()), 0);
  const auto j = read_json(json);
  const auto& m = j["variants"]["full"]["sequences"][seq.name];
  EXPECT_EQ(m["objects"], 3 * 30);
  EXPECT_EQ(m["unique_objects"], 3);
  for (const char* k : {"mota", "idf1", "hota", "det_a", "ass_a"}) {
    EXPECT_LE(m[k].get<double>(), 1.0) << k;
    EXPECT_GT(m[k].get<double>(), 0.3) << k << ": the synthetic targets are tracked";
  }
  EXPECT_EQ(j["variants"]["full"]["summary"]["mota"], m["mota"]); // one sequence

  ASSERT_EQ(run(dir + " --detector ncc --variants full --export-mot " + exported.string()), 0);
  const std::string gt = (exported / "gt" / (seq.name + ".txt")).string();
  const std::string tracks = (exported / "full" / (seq.name + ".txt")).string();
  const fs::path self = scratch / "self.json", files = scratch / "files.json";
  ASSERT_EQ(run("--score-mot " + gt + " " + gt + " --json " + self.string()), 0);
  for (const char* k : {"mota", "idf1", "idp", "idr", "hota", "det_a", "ass_a", "loc_a"})
    EXPECT_NEAR(read_json(self)["mot"][k].get<double>(), 1.0, 1e-9) << k;
  ASSERT_EQ(run("--score-mot " + gt + " " + tracks + " --json " + files.string()), 0);
  const auto f = read_json(files)["mot"];
  for (const char* k : {"mota", "idf1", "hota"}) // the files print boxes to 1e-3 px
    EXPECT_NEAR(f[k].get<double>(), m[k].get<double>(), 1e-3) << k;
  EXPECT_NE(run("--score-mot " + gt), 0); // two files
}

// The detector-only peer on the real crowd clip: YOLOX-nano's people
// associated by ByteTrack follow most of the crowd (the clip's people
// enter and leave; first-frame targets cannot follow those who come later),
// and so do targets the detector starts for the paper's tracker.
TEST(EvalCli, TheDetectorOnlyPeerAndAutomaticTargetsFollowTheCrowd) {
  const std::string data = resolve_data_dir();
  const fs::path clip = fs::path(data) / "multi" / "tud_stadtmitte_a";
  if (data.empty() || !fs::is_directory(clip))
    GTEST_SKIP() << "the crowd clip is not here: set MOTIONTRACK_DATA";
  const fs::path json = motiontrack::test::scratch_dir() / "peer.json";
  ASSERT_EQ(
      run(clip.string() + " --variants full,bytetrack --mot --cadence 2 --json " + json.string()),
      0);
  const auto j = read_json(json);
  EXPECT_EQ(j["cadence"], 2);
  const auto& peer = j["variants"]["bytetrack"]["summary"];
  EXPECT_GT(peer["mota"].get<double>(), 0.5);
  EXPECT_GT(peer["idf1"].get<double>(), 0.5);
  EXPECT_GT(peer["unique_objects"].get<int>(), 7); // the people who come later too
  // The product's mode: the detector starts the targets, the paper's
  // tracker follows them; far more of the crowd than the first frame's.
  const fs::path auto_json = motiontrack::test::scratch_dir() / "auto.json";
  ASSERT_EQ(run(clip.string() + " --variants full --mot --auto-targets --cadence 2 --json " +
                auto_json.string()),
            0);
  const double first_frame = j["variants"]["full"]["summary"]["mota"].get<double>();
  const double started = read_json(auto_json)["variants"]["full"]["summary"]["mota"].get<double>();
  EXPECT_GT(started, first_frame + 0.2) << "first-frame targets " << first_frame;
  // The server's path (the live pipeline's automatic targets) does as well
  // as the evaluator's: the same rules, the real stages.
  const fs::path live_json = motiontrack::test::scratch_dir() / "live.json";
  ASSERT_EQ(run(clip.string() + " --variants full --mot --auto-targets --live --cadence 2 --json " +
                live_json.string()),
            0);
  const auto live = read_json(live_json);
  EXPECT_EQ(live["path"], "live");
  EXPECT_GT(live["variants"]["full"]["summary"]["mota"].get<double>(), first_frame + 0.2);
  EXPECT_GT(live["variants"]["full"]["summary"]["idf1"].get<double>(), 0.5);
  EXPECT_NE(run(clip.string() + " --variants full --mot --live"), 0) << "--live --mot needs "
                                                                        "--auto-targets";
}

TEST(EvalCli, BadArgumentsAreRefused) {
  EXPECT_NE(run("--variants warp"), 0);
  EXPECT_NE(run("--detector ncc --synthetic-frames 10 --variants bytetrack"), 0); // --mot's peer
  EXPECT_NE(run("--detector ncc --synthetic-frames 10 --variants full --mot --cadence 0"), 0);
  EXPECT_NE(run("--detector yolo"), 0);
  EXPECT_NE(run("/nonexistent/folder"), 0);
  EXPECT_NE(run("--detector nanotrack-v2 --models /nonexistent --synthetic-frames 10"), 0);
}

// A result that cannot be written is an error naming the file, not a
// silent success: the JSON, the trace and the MOT export on a full disk.
TEST(EvalCli, AWriteThatFailsIsAnError) {
  const std::string job = "--detector ncc --synthetic-frames 10 --variants full ";
  for (const std::string& args : {job + "--json /dev/full", job + "--trace /dev/full"}) {
    const auto [out, status] = output_of(args);
    EXPECT_NE(status, 0) << args;
    EXPECT_NE(out.find("/dev/full"), std::string::npos) << out;
  }
}

// Every parameter of the table is an option of the evaluator, with the
// table's range (the variant switches are --variants' business).
TEST(EvalCli, TheHelpListsEveryParameterOfTheTableWithItsRange) {
  const auto [help, status] = output_of("--help");
  ASSERT_EQ(status, 0) << help;
  for (const TrackerOption& o : tracker_options()) {
    const std::string flag = o.flag;
    if (flag.empty())
      continue;
    const std::string first = flag.substr(0, flag.find(','));
    EXPECT_NE(help.find(first), std::string::npos) << first << " is not in --help";
    if (o.is_switch())
      continue;
    std::ostringstream range;
    range << "[" << o.lo << " - " << o.hi << "]";
    const size_t at = help.find(first);
    EXPECT_NE(help.find(range.str(), at), std::string::npos)
        << first << ": its range " << range.str() << " is not in --help";
  }
}

// --config reads a server config's tracker: section as the server does;
// an option given beside it overrides the file, wherever it stands.
TEST(EvalCli, AConfigsTrackerSectionIsReadAndOptionsOverrideIt) {
  const fs::path dir = motiontrack::test::scratch_dir();
  const fs::path cfg = dir / "eval-config.yaml", bad = dir / "eval-config-bad.yaml",
                 out = dir / "eval-config.json";
  std::ofstream(cfg)
      << "server:\n  name: x\ntracker:\n  theta_d: 0.2\n  kalman:\n    r_pos: 0.05\n";
  std::ofstream(bad) << "tracker:\n  theta_d: 1.5\n";
  const std::string job =
      "--detector ncc --synthetic-frames 12 --variants full -q --json " + out.string();
  ASSERT_EQ(output_of("--config " + cfg.string() + " " + job).second, 0);
  EXPECT_DOUBLE_EQ(read_json(out)["parameters"]["tracker.theta_d"].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(read_json(out)["parameters"]["tracker.kalman.r_pos"].get<double>(), 0.05);
  for (const std::string& order :
       {"--config " + cfg.string() + " --theta-d 0.3", "--theta-d 0.3 --config " + cfg.string()}) {
    ASSERT_EQ(output_of(order + " " + job).second, 0) << order;
    const auto p = read_json(out)["parameters"];
    EXPECT_DOUBLE_EQ(p["tracker.theta_d"].get<double>(), 0.3) << order;
    EXPECT_DOUBLE_EQ(p["tracker.kalman.r_pos"].get<double>(), 0.05) << order;
  }
  const auto [refused, status] = output_of("--config " + bad.string() + " " + job);
  EXPECT_NE(status, 0);
  EXPECT_NE(refused.find(bad.string() + ":2:12: tracker.theta_d: 1.5 is out of range [0, 1]"),
            std::string::npos)
      << refused;
}

} // namespace
} // namespace motiontrack
