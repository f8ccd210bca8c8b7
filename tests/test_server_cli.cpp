// motiontrack-server as a user runs it: a bad config is refused at start
// with its file, line and key; a recorded source runs to its end and exits
// 0; SIGTERM drains and exits 0 with the final states logged; /metrics
// answers in Prometheus text on 127.0.0.1.
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "http_test_client.h"
#include "pipeline/common/data_paths.h"
#include "rtsp_test_server.h"
#include "tests/test_support.h"

namespace {

namespace fs = std::filesystem;

struct Child {
  pid_t pid = -1;
  std::string log;
};

std::string write_config(const std::string& name, const std::string& text) {
  const fs::path p = motiontrack::test::scratch_dir() / ("motiontrack_cli_" + name + ".yaml");
  std::ofstream(p) << text;
  return p.string();
}

// Starts the server with its output in a log file.
Child start(const std::vector<std::string>& args) {
  Child c;
  c.log = (motiontrack::test::scratch_dir() / ("motiontrack_cli_" + std::to_string(::getpid()) +
                                               "_" + std::to_string(std::rand()) + ".log"))
              .string();
  c.pid = ::fork();
  if (c.pid == 0) {
    std::freopen(c.log.c_str(), "w", stdout);
    ::dup2(::fileno(stdout), STDERR_FILENO);
    std::vector<char*> argv{const_cast<char*>(MOTIONTRACK_SERVER_BIN)};
    for (const auto& a : args)
      argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    std::_Exit(127);
  }
  return c;
}

int wait_exit(const Child& c, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (::waitpid(c.pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > until) {
      ::kill(c.pid, SIGKILL);
      ::waitpid(c.pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A plain HTTP GET on 127.0.0.1 (the whole response, headers included).
std::string http_get(int port, const std::string& path) {
  return motiontrack::test::http_exchange(
      port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
}

const char* kQuiet = "server:\n  log_interval_s: 1\ndds:\n  enabled: false\n";

} // namespace

TEST(ServerCli, BadConfigIsRefusedWithFileLineAndKey) {
  const std::string cfg = write_config(
      "bad", "pipeline:\n  queue_capacity: 0\nstreams:\n  - id: a\n    uri: synthetic\n");
  const Child c = start({"--config", cfg});
  EXPECT_EQ(wait_exit(c, 30), 2);
  const std::string log = read_file(c.log);
  EXPECT_NE(log.find(cfg + ":2:19: pipeline.queue_capacity: 0 is out of range [1, 64]"),
            std::string::npos)
      << log;
}

TEST(ServerCli, RecordedSourceRunsToItsEndAndExitsZero) {
  const std::string cfg = write_config(
      "end", std::string(kQuiet) + "metrics:\n  enabled: false\ndetector:\n  kind: ncc\n"
                                   "streams:\n  - id: s\n    uri: synthetic\n    realtime: false\n"
                                   "    synthetic:\n      frames: 40\n");
  const Child c = start({"--config", cfg});
  EXPECT_EQ(wait_exit(c, 60), 0);
  const std::string log = read_file(c.log);
  EXPECT_NE(log.find("every stream has ended"), std::string::npos) << log;
  EXPECT_NE(log.find("final: stream s: ended"), std::string::npos) << log;
  EXPECT_NE(log.find("40 processed, 0 dropped"), std::string::npos) << log;
  EXPECT_NE(log.find("final: stream s track 3"), std::string::npos) << log;
}

// A stream's automatic targets asking for a class the object detector does
// not know refuse the start, naming the file, line and key.
TEST(ServerCli, AnUnknownClassOfAutomaticTargetsIsRefusedWithFileLineAndKey) {
  const std::string cfg = write_config(
      "unicorn", std::string(kQuiet) + "metrics:\n  enabled: false\ndetector:\n  kind: ncc\n"
                                       "streams:\n  - id: s\n    uri: synthetic\n"
                                       "    auto_targets:\n      classes: [person, unicorn]\n");
  for (const bool check : {false, true}) { // a start, and --check
    const Child c = check ? start({"--check", "--config", cfg}) : start({"--config", cfg});
    EXPECT_EQ(wait_exit(c, 60), 2) << "a refused config";
    const std::string log = read_file(c.log);
    EXPECT_NE(log.find(cfg + ":13:16: streams[0].auto_targets.classes: 'unicorn' is not a class"),
              std::string::npos)
        << log;
  }
}

// The real crowd clip with no target given: the server's object detector
// (YOLOX-nano) starts the people's tracks, labelled with their class, and
// tracks that are no longer seen end with their reason in the log.
TEST(ServerCli, AutomaticTargetsStartThePeopleOfACrowdAndEndThemWithAReason) {
  const std::string data = motiontrack::resolve_data_dir();
  const fs::path clip = fs::path(data) / "multi" / "tud_stadtmitte_a";
  if (data.empty() || !fs::is_directory(clip))
    GTEST_SKIP() << "the crowd clip is not here: set MOTIONTRACK_DATA";
  const std::string cfg =
      write_config("crowd", std::string(kQuiet) +
                                "metrics:\n  enabled: false\nstreams:\n  - id: street\n"
                                "    uri: " +
                                clip.string() +
                                "\n"
                                "    auto_targets:\n      every_frames: 5\n");
  const Child c = start({"--config", cfg});
  EXPECT_EQ(wait_exit(c, 300), 0);
  const std::string log = read_file(c.log);
  int started = 0;
  for (size_t at = log.find("(person) starts at"); at != std::string::npos;
       at = log.find("(person) starts at", at + 1))
    ++started;
  EXPECT_GE(started, 6) << "the clip shows 6 to 9 people at a time\n" << log;
  EXPECT_NE(log.find("stream street: track 1 (person) starts at"), std::string::npos) << log;
  EXPECT_NE(log.find("ended: not seen"), std::string::npos) << log;
  EXPECT_NE(log.find("final: stream street: ended"), std::string::npos) << log;
  EXPECT_NE(log.find("(person): tracking at"), std::string::npos) << log;
}

TEST(ServerCli, SigtermDrainsPublishesFinalStatesAndExitsZero) {
  const int port = motiontrack::test::free_port();
  const std::string cfg = write_config(
      "term",
      std::string(kQuiet) + "metrics:\n  port: " + std::to_string(port) +
          "\ndetector:\n  kind: ncc\nstreams:\n  - id: cam\n    uri: synthetic\n"
          "    realtime: true\n    loop: true\n    synthetic:\n      track_targets: true\n");
  const Child c = start({"--config", cfg});
  // /metrics answers once the server is up.
  std::string metrics;
  const std::string live = "motiontrack_stream_state{stream=\"cam\",state=\"live\"} 1";
  for (int i = 0; i < 200 && metrics.find(live) == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    metrics = http_get(port, "/metrics");
  }
  EXPECT_NE(metrics.find("HTTP/1.1 200 OK"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("text/plain; version=0.0.4"), std::string::npos);
  // Contained faults are a metric of their own (none here).
  EXPECT_NE(metrics.find("# TYPE motiontrack_faults_total counter"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("# TYPE motiontrack_frames_dropped_total counter"), std::string::npos);
  // The heap, to tell a leak (in use) from memory the allocator keeps.
  EXPECT_NE(metrics.find("\nmotiontrack_heap_in_use_bytes "), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("\nmotiontrack_heap_free_kept_bytes "), std::string::npos) << metrics;
  EXPECT_NE(metrics.find(
                "motiontrack_stage_seconds{stream=\"cam\",stage=\"detection\",quantile=\"0.99\"}"),
            std::string::npos);
  EXPECT_NE(metrics.find(live), std::string::npos) << metrics;
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ::kill(c.pid, SIGTERM);
  EXPECT_EQ(wait_exit(c, 30), 0);
  const std::string log = read_file(c.log);
  EXPECT_NE(log.find("Terminated: stopping"), std::string::npos) << log;
  EXPECT_NE(log.find("final: stream cam: ended"), std::string::npos) << log;
  EXPECT_NE(log.find("final: stream cam track 1"), std::string::npos) << log;
  EXPECT_NE(log.find("stream cam: live,"), std::string::npos) << "the periodic status line";
}
