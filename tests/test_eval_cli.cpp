// motiontrack-eval end to end: the built-in synthetic job and one real
// sequence, through the real binary, checking its JSON.
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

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
  const fs::path out = fs::temp_directory_path() / "motiontrack-eval-synthetic.json";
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

TEST(EvalCli, RealSequenceWithPeersAndPlot) {
  MT_REQUIRE_DATA(dir, "davis_drift-chicane");
  const fs::path out = fs::temp_directory_path() / "motiontrack-eval-real.json";
  const fs::path png = fs::temp_directory_path() / "motiontrack-eval-real.png";
  fs::remove(png);
  ASSERT_EQ(run(dir + " --detector ncc --stride 2 --variants baseline,full,kcf --json " +
                out.string() + " --plot " + png.string()),
            0);
  const auto j = read_json(out);
  EXPECT_EQ(j["stride"], 2);
  EXPECT_EQ(j["variants"]["kcf"]["summary"]["frames"], 26);
  EXPECT_TRUE(j["variants"]["full"]["sequences"].contains("davis_drift-chicane"));
  EXPECT_GT(fs::file_size(png), 1000u);
}

TEST(EvalCli, BadArgumentsAreRefused) {
  EXPECT_NE(run("--variants warp"), 0);
  EXPECT_NE(run("--detector yolo"), 0);
  EXPECT_NE(run("/nonexistent/folder"), 0);
  EXPECT_NE(run("--detector nanotrack-v2 --models /nonexistent --synthetic-frames 10"), 0);
}

} // namespace
