// The cameras added and removed at runtime, kept in the state file
// (server/runtime_streams.h), and one stream entry read by the config's
// rules (parse_stream_entry).
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "pipeline/live/live_pipeline.h"
#include "server/config.h"
#include "server/dds_bridge.h"
#include "server/runtime_streams.h"
#include "tests/test_support.h"

namespace motiontrack {
namespace {

namespace fs = std::filesystem;

class RuntimeStreamsTest : public testing::Test {
protected:
  void SetUp() override {
    dir_ = motiontrack::test::scratch_dir() /
           ("motiontrack-state-" + std::to_string(::getpid()) + "-" +
            testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string state() const { return (dir_ / "my.streams.yaml").string(); }
  std::string refusal() const {
    try {
      RuntimeStreams s(state(), dir_.string());
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "(accepted)";
  }
  void write(const std::string& text) const { std::ofstream(state()) << text; }
  fs::path dir_;
};

StreamParams configured(const std::string& id) {
  StreamParams s;
  s.id = id;
  s.source.uri = "synthetic";
  return s;
}

std::vector<std::string> ids(const std::vector<StreamParams>& streams) {
  std::vector<std::string> out;
  for (const auto& s : streams)
    out.push_back(s.id);
  return out;
}

TEST_F(RuntimeStreamsTest, NoFileChangesNothing) {
  const RuntimeStreams s(state(), dir_.string());
  EXPECT_FALSE(s.changes());
  EXPECT_EQ(ids(s.apply({configured("a"), configured("b")})), (std::vector<std::string>{"a", "b"}));
  EXPECT_FALSE(fs::exists(state())) << "nothing is written until something changes";
}

// What was added and removed comes back at the next start, the added
// entries read again by the config's rules (relative paths from the
// config's folder), and no temporary file is left beside it.
TEST_F(RuntimeStreamsTest, ChangesAreKeptAcrossARestart) {
  {
    RuntimeStreams s(state(), dir_.string());
    s.added("cam 5", "id: \"cam 5\"\nuri: clips/door.mp4\nrealtime: true\n");
    s.removed("b"); // a configured camera
    s.added("tmp", "id: tmp\nuri: synthetic\n");
    s.removed("tmp");                                      // an added one: simply gone
    s.added("b", "id: b\nuri: rtsp://127.0.0.1:8554/b\n"); // b again, from a new entry
  }
  EXPECT_FALSE(fs::exists(state() + ".tmp"));
  const RuntimeStreams s(state(), dir_.string());
  EXPECT_TRUE(s.changes());
  const auto streams = s.apply({configured("a"), configured("b")});
  ASSERT_EQ(ids(streams), (std::vector<std::string>{"a", "cam 5", "b"}));
  EXPECT_EQ(streams[1].source.uri, (dir_ / "clips/door.mp4").lexically_normal().string());
  EXPECT_TRUE(streams[1].source.realtime);
  EXPECT_EQ(streams[2].source.uri, "rtsp://127.0.0.1:8554/b");
}

// A broken state file is refused at start, naming the file, the entry and
// the key, as a config is.
TEST_F(RuntimeStreamsTest, ABrokenStateFileIsRefusedWithItsEntryAndKey) {
  write("added: [\n");
  EXPECT_NE(refusal().find("not valid YAML"), std::string::npos) << refusal();
  write("cameras: []\n");
  EXPECT_NE(refusal().find("cameras: unknown key"), std::string::npos) << refusal();
  write("added:\n  - \"id: x\\nuri: synthetic\\nrealtim: true\\n\"\n");
  EXPECT_NE(refusal().find("added[0]:3:1: stream.realtim: unknown key"), std::string::npos)
      << refusal();
  write("added:\n  - \"id: x\\nuri: synthetic\\n\"\n  - \"id: x\\nuri: synthetic\\n\"\n");
  EXPECT_NE(refusal().find("stream 'x' is added twice"), std::string::npos) << refusal();
  write("removed:\n  - \"a\\u001b[2J\"\n");
  EXPECT_NE(refusal().find("removed[0]: stream id holds a control character"), std::string::npos)
      << refusal();
  // The config edited since: a camera both configured and added.
  write("added:\n  - \"id: a\\nuri: synthetic\\n\"\n");
  const RuntimeStreams s(state(), dir_.string());
  EXPECT_THROW(s.apply({configured("a")}), ConfigError);
}

TEST_F(RuntimeStreamsTest, AStateFileThatCannotBeWrittenIsAnErrorAndChangesNothing) {
  RuntimeStreams s((dir_ / "no-such-folder" / "x.streams.yaml").string(), dir_.string());
  EXPECT_THROW(s.added("c", "id: c\nuri: synthetic\n"), std::runtime_error);
  EXPECT_FALSE(s.changes()) << "the change is undone when it cannot be kept";
}

TEST(StreamEntry, IsReadByTheConfigsRules) {
  const StreamParams s =
      parse_stream_entry("id: cam\nuri: synthetic\nstandby: true\n", "add-stream", "/tmp");
  EXPECT_EQ(s.id, "cam");
  EXPECT_TRUE(s.standby);
  const auto refusal = [](const std::string& text) {
    try {
      parse_stream_entry(text, "add-stream", "/tmp");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(refusal("- a\n- b\n").find("expected a stream entry"), std::string::npos);
  EXPECT_NE(refusal("id: cam\n").find("add-stream:1:1: stream: missing the required key 'uri'"),
            std::string::npos)
      << refusal("id: cam\n");
  EXPECT_NE(refusal("id: cam\nuri: http://x/\n").find("stream.uri"), std::string::npos);
}

// A sink that holds the publish stage until it is let go, so a stream's
// last frames cannot drain.
class HeldSink : public TrackSink {
public:
  void on_frame(const FrameTracks&) override {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return !held_; });
  }
  void let_go() {
    std::lock_guard lock(mu_);
    held_ = false;
    cv_.notify_all();
  }

private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool held_ = true;
};

// The command thread answers every command, so a remove-stream whose
// stream cannot drain is answered within a second as going (callers time
// out after 3 s by default), and the stream still goes when it can.
TEST_F(RuntimeStreamsTest, ARemovalSlowToDrainIsAnsweredAsGoingAndStillHappens) {
  StreamParams s = configured("held");
  s.source.realtime = true;
  s.source.loop = true;
  LivePipelineParams lp;
  lp.workers = 1;
  DetectorParams d;
  d.kind = DetectorKind::Ncc;
  LivePipeline pipeline(lp, TrackerParams::variant("full"), d, {s});
  auto sink = std::make_shared<HeldSink>();
  pipeline.add_sink(sink);
  RuntimeStreams streams(state(), dir_.string());
  CommandTarget target{pipeline, "srv", &streams, dir_.string()};
  pipeline.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(300)); // frames reach the held sink

  net::CommandData c;
  c.kind = net::CommandKind::RemoveStream;
  c.stream_id = "held";
  const auto t0 = std::chrono::steady_clock::now();
  const net::ReplyData r = net::wait_for_reply(handle_command(target, c));
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(r.ok) << r.error;
  EXPECT_NE(r.note.find("removal under way"), std::string::npos) << r.note;
  EXPECT_LT(took, 2.5) << "answered before a caller's 3 s timeout";
  EXPECT_EQ(pipeline.stream_ids(), std::vector<std::string>{"held"}) << "not drained yet";
  EXPECT_FALSE(net::wait_for_reply(handle_command(target, c)).ok) << "already being removed";

  sink->let_go();
  for (int i = 0; i < 200 && !pipeline.stream_ids().empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_TRUE(pipeline.stream_ids().empty()) << "the stream went once it could drain";
  EXPECT_FALSE(RuntimeStreams(state(), dir_.string()).apply({configured("held")}).size())
      << "and stays removed across a restart";
  pipeline.stop();
}

} // namespace
} // namespace motiontrack
