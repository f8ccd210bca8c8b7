// A reader built before members were appended to Track and FrameTracks
// (tests/wire/motiontrack_before_class.idl: no class, score or reasons)
// still matches the server's topics and reads every frame's tracks: the
// types are @appendable, so the members it does not know are skipped. The
// server is the real motiontrack-server, in a process of its own.
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include <dds/dds.h>
#include <gtest/gtest.h>

#include "motiontrack_before_class.h" // idlc, from the older IDL
#include "tests/test_support.h"

namespace {

TEST(WireCompat, AReaderBuiltBeforeTheAppendedMembersReadsTheServersFrames) {
  const int domain = 97; // no other test of this process uses it
  const std::string cfg = motiontrack::test::scratch("wire_compat.yaml");
  std::ofstream(cfg) << "metrics:\n  enabled: false\nserver:\n  log_interval_s: 0\n"
                        "detector:\n  kind: ncc\n"
                        "dds:\n  domain: "
                     << domain
                     << "\n  reliable_tracks: true\n  track_history: 64\n"
                        "  wait_for_readers_s: 20\n"
                        "streams:\n  - id: old\n    uri: synthetic\n    realtime: false\n"
                        "    synthetic:\n      frames: 30\n";
  // Loopback only, as every participant of the tests (the server's too:
  // its dds.config default).
  ::setenv("CYCLONEDDS_URI",
           ("file://" + std::string(MOTIONTRACK_SOURCE_DIR) + "/configs/cyclonedds-loopback.xml")
               .c_str(),
           1);
  const dds_entity_t participant = dds_create_participant(domain, nullptr, nullptr);
  ASSERT_GT(participant, 0);
  const dds_entity_t topic = dds_create_topic(participant, &motiontrack_wire_FrameTracks_desc,
                                              "motiontrack/FrameTracks", nullptr, nullptr);
  ASSERT_GT(topic, 0) << dds_strretcode(topic);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  dds_qset_ownership(qos, DDS_OWNERSHIP_EXCLUSIVE); // as the server's writers (net/topics.h)
  const dds_entity_t reader = dds_create_reader(participant, topic, qos, nullptr);
  dds_delete_qos(qos);
  ASSERT_GT(reader, 0) << dds_strretcode(reader);

  const pid_t server = ::fork();
  if (server == 0) {
    ::freopen("/dev/null", "w", stdout);
    ::execl(MOTIONTRACK_SERVER_BIN, MOTIONTRACK_SERVER_BIN, "--config", cfg.c_str(), nullptr);
    std::_Exit(127);
  }
  int frames = 0, with_tracks = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (frames < 30 && std::chrono::steady_clock::now() < until) {
    void* samples[8] = {};
    dds_sample_info_t infos[8];
    const int n = dds_take(reader, samples, infos, 8, 8);
    ASSERT_GE(n, 0) << dds_strretcode(n);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data)
        continue;
      const auto* f = static_cast<const motiontrack_wire_FrameTracks*>(samples[i]);
      EXPECT_STREQ(f->stream_id, "old");
      EXPECT_EQ(f->width, 640u);
      EXPECT_EQ(f->frame_seq, frames) << "every frame, in order";
      if (f->tracks._length == 3) {
        ++with_tracks;
        const motiontrack_wire_Track& t = f->tracks._buffer[2];
        EXPECT_EQ(t.track_id, 3);
        EXPECT_GT(t.box.w, 0.0f);
        EXPECT_STREQ(t.label, "synthetic-3") << "the members after the ones it knows are skipped";
      }
      ++frames;
    }
    dds_return_loan(reader, samples, n);
    if (n == 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  int status = 0;
  ::waitpid(server, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(frames, 30);
  EXPECT_EQ(with_tracks, 30) << "the scene's three targets on every frame";
  dds_delete(participant);
}

} // namespace
