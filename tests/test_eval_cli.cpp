// motiontrack-eval end to end: the built-in synthetic job and a folder of
// footage (synthetic, and a real sequence when present), through the real
// binary, checking its JSON.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "pipeline/eval/sequence.h"
#include "tests/synthetic_footage.h"
#include "tests/test_support.h"

namespace motiontrack {
namespace {

namespace fs = std::filesystem;

int run(const std::string& args) {
  const std::string cmd = std::string(MOTIONTRACK_EVAL_BIN) + " " + args + " -q > /dev/null 2>&1";
  return std::system(cmd.c_str());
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

TEST(EvalCli, BadArgumentsAreRefused) {
  EXPECT_NE(run("--variants warp"), 0);
  EXPECT_NE(run("--detector yolo"), 0);
  EXPECT_NE(run("/nonexistent/folder"), 0);
  EXPECT_NE(run("--detector nanotrack-v2 --models /nonexistent --synthetic-frames 10"), 0);
}

} // namespace
} // namespace motiontrack
