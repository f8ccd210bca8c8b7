// The DDS layer on real Cyclone DDS, loopback only (configs/cyclonedds-
// loopback.xml, or CYCLONEDDS_URI when set to an equivalent): a server and
// two clients on a sequence source, a late joiner, command refusals, a
// client that comes and goes, and a killed server. Stream ids carry the
// process id, so that another test process on the same domain is not
// mistaken for this one.
#include <atomic>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <opencv2/videoio.hpp>

#include <net/if.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <sys/resource.h>

#include <gtest/gtest.h>
#ifdef MOTIONTRACK_ASAN
#include <sanitizer/lsan_interface.h>
#endif

#include "client/track_formats.h"
#include "net/client.h"
#include "net/command_server.h"
#include "net/heap_use.h"
#include "net/limits.h"
#include "net/participant.h"
#include "net/publisher.h"
#include "net/topics.h"
#include "net/track_json.h"
#include "net/wire_convert.h"
#include "pipeline/eval/sequence.h"
#include "pipeline/live/live_pipeline.h"
#include "server/config.h"
#include "server/dds_bridge.h"
#include "server/server.h"
#include "test_support.h"

namespace motiontrack {

namespace {

std::string unique(const std::string& name) {
  return name + "-" + std::to_string(::getpid());
}

using test::wait_for;

StreamParams synthetic(const std::string& id, int frames, bool realtime) {
  StreamParams s;
  s.id = id;
  s.source.uri = "synthetic";
  s.source.realtime = realtime;
  s.source.loop = realtime;
  s.source.synthetic.frames = frames;
  s.source.synthetic.targets = 2;
  const SyntheticScene scene(s.source.synthetic);
  for (const Box& b : scene.truth(0))
    s.targets.push_back({b, "t"});
  return s;
}

DetectorParams ncc() {
  DetectorParams d;
  d.kind = DetectorKind::Ncc;
  return d;
}

// A server in this process: pipeline, publisher, command server.
struct InProcessServer {
  InProcessServer(const std::vector<StreamParams>& streams, const net::QosParams& qos,
                  int max_per_stream = 32) {
    LivePipelineParams lp;
    lp.workers = 2;
    lp.max_targets_per_stream = max_per_stream;
    pipeline = std::make_unique<LivePipeline>(lp, TrackerParams::variant("full"), ncc(), streams);
    participant = std::make_unique<net::Participant>();
    publisher = std::make_shared<net::Publisher>(*participant, qos);
    pipeline->add_sink(std::make_shared<DdsTrackSink>(publisher));
    commands = std::make_unique<net::CommandServer>(
        *participant, [this](const net::CommandData& c) { return handle_command(*pipeline, c); });
  }
  ~InProcessServer() {
    commands.reset();
    pipeline->stop();
  }
  std::unique_ptr<LivePipeline> pipeline;
  std::unique_ptr<net::Participant> participant;
  std::shared_ptr<net::Publisher> publisher;
  std::unique_ptr<net::CommandServer> commands;
};

// Runs a program with its stdout discarded; returns its pid.
pid_t spawn(std::vector<std::string> args) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stdout);
    std::vector<char*> argv;
    for (auto& a : args)
      argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    std::_Exit(127);
  }
  return pid;
}

// The scene's first `frames` frames as an MJPEG AVI at 25 fps.
bool write_video(const std::string& path, const SyntheticScene& scene, int frames) {
  cv::VideoWriter w(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                    {scene.params().width, scene.params().height});
  if (!w.isOpened())
    return false;
  for (int i = 0; i < frames; ++i)
    w.write(scene.frame(i));
  return true;
}

// Resident memory of a process (this one by default).
long rss_kib(const std::string& pid = "self") {
  std::ifstream in("/proc/" + pid + "/statm");
  long size = 0, resident = 0;
  in >> size >> resident;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

} // namespace

// tests/own_network.cpp: this process has a network of its own, so that no
// participant elsewhere on the machine shares its domains.
TEST(Dds, TheTestsRunInANetworkOfTheirOwn) {
  if (::geteuid() != 0)
    GTEST_SKIP() << "a network namespace of their own needs root";
  const char* shared = std::getenv("MOTIONTRACK_TEST_SHARED_NETWORK");
  if (shared && *shared && std::string(shared) != "0")
    GTEST_SKIP() << "MOTIONTRACK_TEST_SHARED_NETWORK is set";
  std::vector<std::string> interfaces;
  if (struct if_nameindex* all = ::if_nameindex()) {
    for (const struct if_nameindex* i = all; i->if_index != 0; ++i)
      interfaces.push_back(i->if_name);
    ::if_freenameindex(all);
  }
  EXPECT_EQ(interfaces, std::vector<std::string>{"lo"});
}

TEST(Dds, TwoClientsReceiveEveryFrameInOrderAndALateJoinerGetsTheStatus) {
  net::QosParams qos;
  qos.reliable_tracks = true; // the product default is best-effort; "every frame" asks reliable
  qos.track_history = 64;
  const std::string id = unique("seq");
  StreamParams sp = synthetic(id, 60, false);
  sp.masks = true;
  InProcessServer server({sp}, qos);
  net::Participant pa, pb;
  net::Client a(pa, qos, id), b(pb, qos, id);
  ASSERT_TRUE(wait_for([&] { return server.publisher->frame_readers() >= 2; }, 10))
      << "the clients' readers were not matched";
  server.pipeline->start();
  ASSERT_TRUE(server.pipeline->wait_until_done(60));
  for (net::Client* c : {&a, &b}) {
    std::vector<net::FrameData> got;
    for (int i = 0; i < 200 && got.size() < 60; ++i)
      for (auto& f : c->frames(0.1))
        got.push_back(std::move(f));
    ASSERT_EQ(got.size(), 60u) << "every frame reaches every client";
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].frame_seq, int64_t(i)) << "in order";
      EXPECT_EQ(got[i].stream_id, id);
      EXPECT_EQ(got[i].width, 640u);
      ASSERT_EQ(got[i].tracks.size(), 2u);
      EXPECT_EQ(got[i].tracks[0].track_id, 1);
      EXPECT_GE(got[i].publish_ns, got[i].capture_ns);
      if (i > 0 && got[i].tracks[0].state == net::TrackState::Tracking) {
        // The mask travels RLE-encoded and decodes to the box's size.
        const auto& t = got[i].tracks[0];
        ASSERT_FALSE(t.mask_counts.empty()) << "frame " << i;
        uint64_t total = 0;
        for (uint32_t c : t.mask_counts)
          total += c;
        EXPECT_EQ(total, uint64_t(t.mask_width) * t.mask_height);
        EXPECT_NEAR(double(t.mask_width), t.box.w, 1.0);
        // The covariance diagonal and the prediction for the next frame travel too.
        EXPECT_GT(t.covariance[0], 0.0f);
        EXPECT_GT(t.predicted.w, 0.0f);
        EXPECT_GE(t.search_region.w, t.predicted.w);
      }
    }
  }
  server.pipeline->stop();
  // A client that joins now still gets the stream's status (transient-local).
  server.publisher->publish_status(to_net(server.pipeline->status()[0]));
  net::Participant pc;
  net::Client late(pc, qos);
  const auto streams = late.streams(5);
  const auto it = std::find_if(streams.begin(), streams.end(),
                               [&](const net::StatusData& s) { return s.stream_id == id; });
  ASSERT_NE(it, streams.end()) << "the late joiner got no status";
  EXPECT_EQ(it->state, "ended");
  EXPECT_EQ(it->processed, 60u);
  EXPECT_EQ(it->kind, "synthetic");
}

// What the object detector took a track for (class and score) and why a
// track ended travel over DDS, and through the client's JSON and back.
TEST(Dds, ClassScoreAndEndReasonsTravelWithTheTracks) {
  net::QosParams qos;
  qos.reliable_tracks = true;
  const std::string id = unique("class");
  net::Participant ps, pc;
  net::Publisher publisher(ps, qos);
  net::Client client(pc, qos, id);
  ASSERT_TRUE(wait_for([&] { return publisher.frame_readers() >= 1; }, 10));
  net::FrameData f;
  f.stream_id = id;
  f.frame_seq = 7;
  f.width = 640;
  f.height = 480;
  net::TrackData t;
  t.stream_id = id;
  t.track_id = 3;
  t.frame_seq = 7;
  t.box = {10, 20, 30, 60};
  t.label = t.object_class = "person";
  t.class_score = 0.87f;
  net::TrackData given = t;
  given.track_id = 4;
  given.label = "door";
  given.object_class.clear();
  given.class_score = 0;
  f.tracks = {t, given};
  f.ended = {1, 2};
  f.ended_reasons = {"left the frame", "not seen"};
  publisher.publish_frame(f);
  std::vector<net::FrameData> got;
  for (int i = 0; i < 100 && got.empty(); ++i)
    got = client.frames(0.1);
  ASSERT_EQ(got.size(), 1u);
  ASSERT_EQ(got[0].tracks.size(), 2u);
  EXPECT_EQ(got[0].tracks[0].object_class, "person");
  EXPECT_FLOAT_EQ(got[0].tracks[0].class_score, 0.87f);
  EXPECT_EQ(got[0].tracks[1].object_class, "");
  EXPECT_EQ(got[0].ended, (std::vector<int32_t>{1, 2}));
  EXPECT_EQ(got[0].ended_reasons, (std::vector<std::string>{"left the frame", "not seen"}));
  // The client's JSON (watch --format json, recordings) carries them too,
  // and a recording without them (made before) still reads.
  const nlohmann::json j = frame_to_json(got[0]);
  EXPECT_EQ(j["tracks"][0]["class"], "person");
  EXPECT_FALSE(j["tracks"][1].contains("class"));
  const net::FrameData back = frame_from_json(j);
  EXPECT_EQ(back.tracks[0].object_class, "person");
  EXPECT_FLOAT_EQ(back.tracks[0].class_score, 0.87f);
  EXPECT_EQ(back.ended_reasons, got[0].ended_reasons);
  nlohmann::json old = j;
  old.erase("ended_reasons");
  old["tracks"][0].erase("class");
  old["tracks"][0].erase("class_score");
  EXPECT_TRUE(frame_from_json(old).ended_reasons.empty());
  nlohmann::json bad = j;
  bad["ended_reasons"] = {"only one"};
  EXPECT_THROW(frame_from_json(bad), std::runtime_error);
}

// A participant that reads the Command topic and never answers (a recorder
// or a monitor on the domain) must not hold every command back until its
// timeout: the caller waited for as many reply writers as Command readers.
TEST(Dds, ACommandReaderThatNeverAnswersDoesNotStallCommands) {
  const std::string id = unique("quiet");
  InProcessServer server({synthetic(id, 300, true)}, {});
  server.pipeline->start();
  ASSERT_TRUE(wait_for([&] { return server.pipeline->status()[0].size.width > 0; }, 10));
  net::Participant quiet_participant;
  net::Qos q;
  net::command_qos(q.q);
  const net::Entity quiet(net::check(
      dds_create_reader(quiet_participant.handle(),
                        net::create_topic(quiet_participant.handle(), net::TopicKind::Commands),
                        q.q, nullptr),
      "create the quiet Command reader"));
  net::Participant p;
  net::Client client(p);
  net::CommandData list;
  list.kind = net::CommandKind::ListTargets;
  list.stream_id = id;
  for (int i = 0; i < 3; ++i) {
    const auto r = client.call(list, 5);
    ASSERT_TRUE(r.has_value()) << "call " << i << " timed out";
    EXPECT_TRUE(r->ok) << r->error;
    EXPECT_EQ(r->targets.size(), 2u);
  }
  // Not vacuous: the quiet reader was there and matched the client's writer.
  dds_subscription_matched_status_t m{};
  dds_get_subscription_matched_status(quiet.get(), &m);
  EXPECT_GE(m.current_count, 1u);
}

TEST(Dds, BadCommandsAreRefusedWithTheProblemNamedAndChangeNothing) {
  const std::string id = unique("cmd");
  InProcessServer server({synthetic(id, 300, true)}, {}, /*max_per_stream=*/3);
  server.pipeline->start();
  ASSERT_TRUE(wait_for([&] { return server.pipeline->status()[0].size.width > 0; }, 10));
  net::Participant p;
  net::Client client(p);
  const auto call = [&](net::CommandKind kind, const std::string& stream, net::BoxF box,
                        int track = 0, const std::string& label = {}) {
    net::CommandData c;
    c.kind = kind;
    c.stream_id = stream;
    c.box = box;
    c.track_id = track;
    c.label = label;
    const auto r = client.call(c, 10);
    EXPECT_TRUE(r.has_value()) << "no reply";
    return r.value_or(net::ReplyData{});
  };
  const auto refused = [&](const net::ReplyData& r, const std::string& part) {
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find(part), std::string::npos) << r.error;
  };
  using K = net::CommandKind;
  refused(call(K::AddTarget, unique("nope"), {1, 1, 10, 10}), "unknown stream");
  refused(call(K::AddTarget, id, {650, 10, 50, 50}), "not inside the 640x480 frame");
  refused(call(K::AddTarget, id, {NAN, 10, 50, 50}), "non-finite");
  refused(call(K::RemoveTarget, id, {}, 99), "has no target 99");
  // Text that would forge log lines or grow every sample is refused, named.
  refused(call(K::AddTarget, id, {300, 200, 40, 40}, 0, "\x1b[2Jowned\nfake log line"),
          "label holds a control character (byte 0)");
  refused(call(K::AddTarget, id, {300, 200, 40, 40}, 0, std::string(100 * 1024, 'a')),
          "label is 102400 bytes long, more than the 64 allowed");
  refused(call(K::AddTarget, id, {300, 200, 40, 40}, 0, "\xff\xfe"), "label is not UTF-8");
  refused(call(K::ListTargets, id + "\n", {}), "stream_id holds a control character");
  const net::ReplyData ok = call(K::AddTarget, id, {300, 200, 40, 40});
  ASSERT_TRUE(ok.ok) << ok.error;
  EXPECT_EQ(ok.track_id, 3);
  refused(call(K::AddTarget, id, {100, 100, 30, 30}), "already has 3 targets (the limit)");
  // Nothing changed by the refusals: the 2 configured targets and the one added.
  const net::ReplyData list = call(K::ListTargets, id, {});
  ASSERT_TRUE(list.ok);
  ASSERT_EQ(list.targets.size(), 3u);
  EXPECT_EQ(list.targets[2].track_id, 3);
}

// The server's parts as the binary owns them (server/server.h): a Server
// left without stop(), as an exception or an early return leaves it, still
// stops its streams, publishes the final states before its participant
// goes and joins every thread; and one whose start fails half-way (the
// metrics port taken) takes down what it had built.
TEST(Dds, AServerLeftWithoutStopPublishesItsFinalStatesAndJoins) {
  const std::string id = unique("owned");
  const std::string yaml = "metrics:\n  address: 127.0.0.1\n  port: 0\n"
                           "dds:\n  preview:\n    enabled: true\n"
                           "detector:\n  kind: ncc\n"
                           "streams:\n  - id: " +
                           id + "\n    uri: synthetic\n    realtime: true\n    loop: true\n";
  ServerConfig cfg = parse_config(yaml, "owned.yaml");
  resolve_detector(cfg);
  cfg.log_interval_s = 0;
  net::Participant p;
  net::Client client(p, {}, id);
  int metrics_port = 0;
  {
    Server server(cfg);
    metrics_port = server.metrics_port();
    EXPECT_GT(metrics_port, 0);
    server.start();
    bool live = false;
    for (int i = 0; i < 100 && !live; ++i)
      for (const auto& st : client.streams(0.1))
        live = live || (st.stream_id == id && st.state == "live");
    ASSERT_TRUE(live) << "the stream never went live";
    // Taking the same port fails at construction; nothing of it is left.
    ServerConfig clash = cfg;
    clash.metrics.port = metrics_port;
    clash.dds.enabled = true;
    EXPECT_THROW(Server{clash}, std::runtime_error);
  } // no stop(): the destructor's order does it
  std::string state;
  for (int i = 0; i < 50 && state != "ended"; ++i)
    for (const auto& st : client.streams(0.1))
      if (st.stream_id == id)
        state = st.state;
  EXPECT_EQ(state, "ended") << "the final state was not published before the participant went";
}

// Cameras at runtime over DDS: add-stream reaches the
// server it names and is read by the config's rules; remove-stream takes a
// configured camera away and the clients stop listing it; both are kept in
// the state file, so a restarted server runs what the last one ran.
TEST(Dds, CamerasAddedAndRemovedAtRuntimeAreKeptAcrossARestart) {
  namespace fs = std::filesystem;
  const fs::path dir = test::scratch_dir() / unique("runtime-streams");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string name = unique("srv"), a = unique("cfg-cam"), b = unique("new-cam");
  {
    std::ofstream(dir / "server.yaml")
        << "server:\n  name: " << name << "\n  log_interval_s: 0\n"
        << "metrics:\n  enabled: false\n"
        << "detector:\n  kind: ncc\n"
        << "pipeline:\n  max_streams: 2\n"
        << "streams:\n  - id: " << a << "\n    uri: synthetic\n    realtime: true\n"
        << "    loop: true\n";
  }
  const auto config = [&] {
    ServerConfig cfg = load_config((dir / "server.yaml").string());
    resolve_detector(cfg);
    return cfg;
  };
  net::Participant p;
  net::Client client(p);
  const auto call = [&](net::CommandKind kind, const std::string& server, const std::string& spec,
                        const std::string& stream = {}) {
    net::CommandData c;
    c.kind = kind;
    c.server = server;
    c.spec = spec;
    c.stream_id = stream;
    const auto r = client.call(c, 30);
    EXPECT_TRUE(r.has_value()) << "no reply";
    return r.value_or(net::ReplyData{});
  };
  const auto listed = [&](const std::string& id, const std::string& state) {
    return wait_for(
        [&] {
          for (const auto& st : client.streams(0.1))
            if (st.stream_id == id && (state.empty() || st.state == state))
              return true;
          return false;
        },
        30);
  };
  const std::string entry = "id: " + b + "\nuri: synthetic\nrealtime: true\nloop: true\n";
  using K = net::CommandKind;
  {
    Server server(config());
    EXPECT_EQ(server.name(), name);
    server.start();
    ASSERT_TRUE(listed(a, "live"));
    // Addressed to another server: not this one's to add.
    net::ReplyData r = call(K::AddStream, "elsewhere", entry);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("this is server '" + name + "'"), std::string::npos) << r.error;
    // Read by the config's rules, with the config's messages.
    r = call(K::AddStream, name, "id: " + b + "\nuri: synthetic\nrealtim: true\n");
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("add-stream:3:1: stream.realtim: unknown key"), std::string::npos)
        << r.error;
    r = call(K::AddStream, name, "id: " + b + "\n");
    EXPECT_NE(r.error.find("missing the required key 'uri'"), std::string::npos) << r.error;
    r = call(K::AddStream, name, "id: s\nuri: synthetic\nstandby: true\n");
    EXPECT_NE(r.error.find("a standby is configured, not added"), std::string::npos) << r.error;
    r = call(K::AddStream, name, std::string(9000, 'x'));
    EXPECT_NE(r.error.find("spec is 9000 bytes long"), std::string::npos) << r.error;

    r = call(K::AddStream, name, entry);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.server, name);
    EXPECT_TRUE(listed(b, "live")) << "the added camera is tracked and listed";
    r = call(K::AddStream, name, "id: third\nuri: synthetic\n");
    EXPECT_EQ(r.error, "3 streams, limit 2");

    r = call(K::RemoveStream, {}, {}, a);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_TRUE(wait_for(
        [&] {
          for (const auto& st : client.streams(0.1))
            if (st.stream_id == a)
              return false;
          return true;
        },
        30))
        << "a removed camera is no longer listed";
    EXPECT_EQ(server.pipeline().stream_ids(), std::vector<std::string>{b});
    r = call(K::RemoveStream, {}, {}, a);
    EXPECT_FALSE(r.ok);
  }
  ASSERT_TRUE(fs::exists(dir / "server.streams.yaml"));
  {
    // A restart runs what the last server ran: the added camera, not the removed one.
    Server server(config());
    EXPECT_EQ(server.pipeline().stream_ids(), std::vector<std::string>{b});
    server.start();
    EXPECT_TRUE(listed(b, "live"));
  }
  fs::remove_all(dir);
}

// A standby whose primary is never seen (both hosts restarted, the
// primary's did not come back) still opens the camera, after the lease
// and the discovery grace, with its own entry's targets; a primary that
// then appears gets the stream back.
TEST(Dds, AStandbyWhosePrimaryIsNeverSeenTakesOverAndHandsBackWhenOneAppears) {
  namespace fs = std::filesystem;
  const fs::path dir = test::scratch_dir() / unique("standby-alone");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string cam = unique("cam");
  const auto config = [&](const std::string& name, bool standby) {
    const fs::path path = dir / (name + ".yaml");
    std::ofstream(path) << "server:\n  name: " << name << "\n  log_interval_s: 0\n"
                        << "metrics:\n  enabled: false\n"
                        << "dds:\n  liveliness_s: 1\n"
                        << "detector:\n  kind: ncc\n"
                        << "streams:\n  - id: " << cam << "\n    uri: synthetic\n"
                        << "    realtime: true\n    loop: true\n    standby: "
                        << (standby ? "true" : "false") << "\n    targets:\n"
                        << "      - {box: [100, 100, 40, 80], label: door}\n";
    ServerConfig cfg = load_config(path.string());
    resolve_detector(cfg);
    return cfg;
  };
  net::Participant p;
  net::Client client(p);
  Server standby(config(unique("standby"), true));
  const auto t0 = std::chrono::steady_clock::now();
  standby.start();
  EXPECT_TRUE(standby.pipeline().stream_ids().empty()) << "not opened at start";
  ASSERT_TRUE(wait_for([&] { return !standby.pipeline().stream_ids().empty(); }, 20))
      << "the standby never took over a stream whose primary it never saw";
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(waited, 5.5) << "taken over before the lease (1 s) and the grace (5 s) had passed";
  std::vector<std::string> labels;
  ASSERT_TRUE(wait_for(
      [&] {
        for (const auto& f : client.frames(0.1))
          if (f.stream_id == cam && !f.tracks.empty()) {
            labels.clear();
            for (const auto& t : f.tracks)
              labels.push_back(t.label);
            return true;
          }
        return false;
      },
      10))
      << "the standby publishes the stream";
  EXPECT_EQ(labels, std::vector<std::string>{"door"}) << "with its entry's own targets";
  // An operator adds a target while the standby has the stream.
  net::CommandData add;
  add.kind = net::CommandKind::AddTarget;
  add.stream_id = cam;
  add.box = {300, 200, 40, 40};
  add.label = "added-on-standby";
  const auto added = client.call(add, 5);
  ASSERT_TRUE(added && added->ok) << (added ? added->error : "no reply");

  Server primary(config(unique("primary"), false));
  primary.start();
  EXPECT_TRUE(wait_for([&] { return standby.pipeline().stream_ids().empty(); }, 20))
      << "the standby hands the stream back to a primary that appears";
  EXPECT_EQ(primary.pipeline().stream_ids(), std::vector<std::string>{cam});
  // What the operator added is not lost: the primary has it now.
  const auto has_it = [&] {
    std::vector<TrackRecord> tracks;
    primary.pipeline().list_targets(cam, tracks);
    return std::any_of(tracks.begin(), tracks.end(),
                       [](const TrackRecord& t) { return t.label == "added-on-standby"; });
  };
  EXPECT_TRUE(wait_for(has_it, 10)) << "the target added on the standby was lost at the hand-back";
  fs::remove_all(dir);
}

TEST(HeapUse, CountsABlockWhileItIsHeldAndNotAfterItIsFreed) {
#if defined(MOTIONTRACK_ASAN) || defined(MOTIONTRACK_TSAN)
  GTEST_SKIP() << "a sanitizer's allocator replaces glibc's, whose counts these are";
#endif
  constexpr size_t kBlock = 8 << 20;
  const net::HeapUse before = net::heap_use();
  auto* block = static_cast<volatile char*>(std::malloc(kBlock));
  ASSERT_NE(block, nullptr);
  block[0] = 1;
  const net::HeapUse held = net::heap_use();
  std::free(const_cast<char*>(block));
  const net::HeapUse after = net::heap_use();
  EXPECT_GE(held.in_use, before.in_use + kBlock);
  EXPECT_LT(after.in_use, held.in_use - kBlock / 2);
}

TEST(HeapUse, TrimGivesBackThePagesOfFreedBlocksThatAKeptOnePins) {
#if defined(MOTIONTRACK_ASAN) || defined(MOTIONTRACK_TSAN)
  GTEST_SKIP() << "a sanitizer's allocator replaces glibc's, whose pages these are";
#endif
  // 48 MB of small blocks from a thread of its own (an arena of its own, as
  // DDS's and the stages' threads have), every 64th kept: the freed ones
  // stay resident, since the kept ones pin the arena's top.
  size_t given = 0;
  std::thread([&] {
    std::vector<void*> blocks(48 << 10);
    for (auto& b : blocks) {
      b = std::malloc(1000);
      std::memset(b, 1, 1000);
    }
    for (size_t i = 0; i < blocks.size(); ++i)
      if (i % 64 != 0)
        std::free(blocks[i]);
    given = net::trim_heap();
    for (size_t i = 0; i < blocks.size(); i += 64)
      std::free(blocks[i]);
  }).join();
  EXPECT_GE(given, size_t(24) << 20);
}

// Each command is an instance of its own (its key: client and request id),
// and so is each reply. Left registered by their writers, each stayed in the
// writer's history index, in every matched reader and in the domain's key
// map for as long as the writers lived (about 1.6 KB a command, server and
// caller together, by heaptrack): a server's and a gateway's memory grew with
// every command (the soak run's slow growth). A server and a caller in this
// process, no pipeline (whose frames in flight would blur the count).
TEST(Dds, AThousandCommandsDoNotGrowTheHeap) {
#if defined(MOTIONTRACK_ASAN) || defined(MOTIONTRACK_TSAN)
  GTEST_SKIP() << "a sanitizer's allocator replaces glibc's, whose counts these are";
#endif
  net::Participant server_side;
  // A budget no sequential client reaches, however fast the machine: this
  // is the heap's test, not the budget's.
  net::CommandBudgetParams unlimited;
  unlimited.rate = unlimited.burst = 1e9;
  const net::CommandServer server(
      server_side,
      [](const net::CommandData& c) {
        net::ReplyData r;
        r.ok = c.stream_id == "known";
        r.error = r.ok ? "" : "unknown stream " + c.stream_id;
        return r;
      },
      unlimited);
  net::Participant p;
  net::Client client(p);
  net::CommandData list;
  list.kind = net::CommandKind::ListTargets;
  list.stream_id = "known";
  const auto calls = [&](int n) {
    for (int i = 0; i < n; ++i) {
      const auto r = client.call(list, 10);
      ASSERT_TRUE(r && r->ok) << "command " << i << ": " << (r ? r->error : "no reply");
    }
  };
  calls(200); // warm-up: the allocator's pools, DDS's own caches
  const net::HeapUse before = net::heap_use();
  calls(1000);
  const net::HeapUse after = net::heap_use();
  const long long grown = (long long)after.in_use - (long long)before.in_use;
  std::printf("1000 commands: heap in use %+lld bytes\n", grown);
  // Measured: +890 KB before the fix, +18 KB after.
  EXPECT_LT(grown, 200 * 1024) << "the heap grew by " << grown << " bytes over 1000 commands";
}

TEST(NetLimits, TextIsCheckedAndMadePrintable) {
  EXPECT_EQ(net::text_problem("cam-1 entrée", 64), "");
  EXPECT_NE(net::text_problem("a\tb", 64), "");
  EXPECT_NE(net::text_problem("\x7f", 64), "");
  EXPECT_NE(net::text_problem("\xc3", 64), ""); // a cut UTF-8 sequence
  EXPECT_NE(net::text_problem(std::string(65, 'x'), 64), "");
  // An add-stream entry is YAML: newlines and tabs, but no other control.
  EXPECT_EQ(net::spec_problem("id: a\n\turi: b\n"), "");
  EXPECT_NE(net::spec_problem("id: a\x1b[2J\n"), "");
  EXPECT_NE(net::spec_problem(std::string(net::kMaxStreamSpecLength + 1, 'x')), "");
  EXPECT_EQ(net::printable("ok é"), "ok é");
  EXPECT_EQ(net::printable("a\nb\x1b\\"), "a\\x0ab\\x1b\\x5c");
  EXPECT_EQ(net::printable(std::string(100, 'z'), 10), std::string(10, 'z') + "... (100 bytes)");
}

namespace {
using BudgetClock = net::CommandBudget::Clock;
BudgetClock::time_point at(double seconds) {
  return BudgetClock::time_point{} + std::chrono::duration_cast<BudgetClock::duration>(
                                         std::chrono::duration<double>(1000 + seconds));
}
} // namespace

TEST(CommandBudget, AWriterGetsItsBurstThenItsRateAndOthersKeepTheirs) {
  net::CommandBudgetParams p;
  p.rate = 10;
  p.burst = 20;
  p.in_flight = 1000;
  net::CommandBudget budget(p);
  int admitted = 0;
  for (int i = 0; i < 100; ++i) {
    const auto a = budget.admit(7, at(0));
    if (a.refusal.empty())
      ++admitted, budget.done(a.budget);
    else
      EXPECT_NE(a.refusal.find("more than 10 commands a second"), std::string::npos) << a.refusal;
  }
  EXPECT_EQ(admitted, 20) << "the burst, all at once";
  EXPECT_TRUE(budget.admit(8, at(0)).refusal.empty()) << "another writer has its own budget";
  // One second later, the rate's worth again.
  admitted = 0;
  for (int i = 0; i < 100; ++i)
    if (const auto a = budget.admit(7, at(1)); a.refusal.empty())
      ++admitted, budget.done(a.budget);
  EXPECT_EQ(admitted, 10);
}

TEST(CommandBudget, CommandsUnderWayAreBoundedPerWriterAndInAll) {
  net::CommandBudgetParams p;
  p.rate = 1e6;
  p.burst = 1e6;
  p.in_flight = 3;
  p.in_flight_total = 5;
  net::CommandBudget budget(p);
  std::vector<uint64_t> held;
  for (int i = 0; i < 3; ++i)
    held.push_back(budget.admit(1, at(0)).budget);
  const auto fourth = budget.admit(1, at(0));
  EXPECT_NE(fourth.refusal.find("3 commands from this client are still being carried out"),
            std::string::npos)
      << fourth.refusal;
  held.push_back(budget.admit(2, at(0)).budget);
  held.push_back(budget.admit(2, at(0)).budget);
  const auto sixth = budget.admit(3, at(0));
  EXPECT_NE(sixth.refusal.find("the server has 5 commands under way"), std::string::npos)
      << sixth.refusal;
  EXPECT_EQ(budget.in_flight(), 5);
  budget.done(held.front());
  EXPECT_TRUE(budget.admit(1, at(0)).refusal.empty()) << "one answered, one more admitted";
}

TEST(CommandBudget, WritersThatWentAreForgottenAndTheTrackedNumberIsBounded) {
  net::CommandBudgetParams p;
  p.rate = 10;
  p.burst = 10;
  p.writers = 100;
  net::CommandBudget budget(p);
  for (uint64_t w = 1; w <= 1000; ++w)
    if (const auto a = budget.admit(w, at(0)); a.refusal.empty())
      budget.done(a.budget);
  EXPECT_LE(budget.writers_known(), 101u) << "the writers beyond the bound share one budget";
  // Idle for longer than a bucket takes to refill: nothing of them is kept.
  budget.admit(5000, at(10));
  EXPECT_EQ(budget.writers_known(), 1u);
}

// A client that writes commands as fast as it likes, never waiting for a
// reply, from a participant of its own; it counts the replies addressed to
// it and those that refused it as busy.
class CommandFlood {
public:
  CommandFlood(const std::string& stream, int per_second, bool unregisters)
      : stream_(stream), per_tick_(per_second / 100), unregisters_(unregisters),
        client_id_("flooder-" + std::to_string(::getpid()) + (unregisters ? "-a" : "-b")) {
    net::Qos q;
    net::command_qos(q.q);
    writer_ = net::Entity(net::check(
        dds_create_writer(p_.handle(), net::create_topic(p_.handle(), net::TopicKind::Commands),
                          q.q, nullptr),
        "create a flooding writer"));
    replies_ = net::Entity(net::check(
        dds_create_reader(p_.handle(), net::create_topic(p_.handle(), net::TopicKind::Replies), q.q,
                          nullptr),
        "create a flooder's reply reader"));
  }
  bool matched() const {
    dds_publication_matched_status_t m{};
    dds_get_publication_matched_status(writer_.get(), &m);
    return m.current_count > 0;
  }
  void start(double seconds) {
    flooding_ = true;
    reader_ = std::thread([this] { read(); });
    writer_thread_ = std::thread([this, seconds] { write(seconds); });
  }
  void join() {
    writer_thread_.join();
    reader_.join();
  }
  bool flooding() const { return flooding_.load(); }
  long sent() const { return sent_.load(); }
  long answered() const { return answered_.load(); }
  long refused() const { return refused_.load(); }

private:
  void write(double seconds) {
    net::CommandData c;
    c.client_id = client_id_;
    c.stream_id = stream_;
    const auto start = std::chrono::steady_clock::now();
    for (int tick = 0; tick < int(seconds * 100); ++tick) { // 10 ms ticks
      for (int k = 0; k < per_tick_; ++k) {
        c.request_id = sent_.load() + 1;
        c.kind = k % 2 ? net::CommandKind::ListTargets : net::CommandKind::RemoveTarget;
        c.track_id = 1000 + int(c.request_id);
        const motiontrack_wire_Command w = net::wire::to_wire(c);
        if (dds_write(writer_.get(), &w) == DDS_RETCODE_OK)
          ++sent_;
        if (unregisters_)
          dds_unregister_instance(writer_.get(), &w);
      }
      std::this_thread::sleep_until(start + std::chrono::milliseconds(10 * (tick + 1)));
    }
    flooding_ = false;
  }
  void read() {
    for (;;) {
      const net::Taken<motiontrack_wire_CommandReply, 64> taken(replies_.get());
      for (int i = 0; i < taken.size(); ++i) {
        if (!taken.info(i).valid_data || net::wire::str(taken[i].client_id) != client_id_)
          continue;
        ++answered_;
        if (!taken[i].ok && std::strncmp(taken[i].error, "busy", 4) == 0)
          ++refused_;
      }
      if (taken.size() == 64)
        continue;
      if (!flooding_)
        return;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  net::Participant p_;
  net::Entity writer_, replies_;
  std::string stream_;
  int per_tick_;
  bool unregisters_;
  std::string client_id_;
  std::atomic<bool> flooding_{false};
  std::atomic<long> sent_{0}, answered_{0}, refused_{0};
  std::thread reader_, writer_thread_;
};

// One client floods the control topic at 5,000 commands a second for 10 s
// (unregistering each, as the client library does) and a hostile one at
// 1,000 a second never unregisters any. The first gets refusals at once;
// the second is cut off; another client's commands are answered within
// their timeout all along, the stream goes on and the server's memory
// stays bounded.
TEST(Dds, ACommandFloodIsRefusedAndOtherClientsAreStillAnswered) {
  const std::string id = unique("flood");
  const std::string cfg = test::scratch("dds_flood.yaml");
  std::ofstream(cfg) << "metrics:\n  enabled: false\ndetector:\n  kind: ncc\n"
                        "server:\n  log_interval_s: 0\nstreams:\n  - id: "
                     << id
                     << "\n    uri: synthetic\n    realtime: true\n"
                        "    loop: true\n    synthetic:\n      track_targets: true\n";
  const pid_t pid = spawn({MOTIONTRACK_SERVER_BIN, "--config", cfg});
  struct Reap {
    pid_t pid;
    ~Reap() { ::kill(pid, SIGTERM), ::waitpid(pid, nullptr, 0); }
  } reap{pid};

  net::Participant p;
  net::Client client(p, {}, id);
  net::CommandData list;
  list.kind = net::CommandKind::ListTargets;
  list.stream_id = id;
  ASSERT_TRUE(wait_for([&] { return client.call(list, 1).value_or(net::ReplyData{}).ok; }, 30))
      << "the server never answered";
  const auto processed = [&] {
    for (const net::StatusData& s : client.streams(1))
      if (s.stream_id == id)
        return s.processed;
    return uint64_t{0};
  };
  CommandFlood flood(id, 5000, true), hostile(id, 1000, false);
  ASSERT_TRUE(wait_for([&] { return flood.matched() && hostile.matched(); }, 10));
  const long rss_before = rss_kib(std::to_string(pid));
  const uint64_t processed_before = processed();
  flood.start(10);
  hostile.start(10);

  // Meanwhile another client's commands, each with the usual 3 s timeout.
  int calls = 0, unanswered = 0;
  long rss_most = rss_before;
  net::CommandData add;
  add.kind = net::CommandKind::AddTarget;
  add.stream_id = id;
  add.box = {300, 200, 40, 40};
  while (flood.flooding()) {
    const auto r = client.call(calls % 5 == 4 ? add : list, 3);
    ++calls;
    if (!r || !r->ok)
      ++unanswered;
    rss_most = std::max(rss_most, rss_kib(std::to_string(pid)));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  flood.join();
  hostile.join();
  const uint64_t processed_after = processed();
  std::printf("flood: %ld commands sent, %ld answered, %ld refused as busy; hostile: %ld sent, "
              "%ld answered; the other client: %d of %d answered; server RSS %ld -> %ld KiB at "
              "most; %llu frames processed meanwhile\n",
              flood.sent(), flood.answered(), flood.refused(), hostile.sent(), hostile.answered(),
              calls - unanswered, calls, rss_before, rss_most,
              (unsigned long long)(processed_after - processed_before));
  EXPECT_GE(flood.sent(), 50000) << "the flood was not a flood";
  EXPECT_EQ(unanswered, 0) << "another client's commands went unanswered during the flood";
  EXPECT_GE(calls, 20);
  // Refusals are answered at their own rate (100 a second); a flood
  // beyond them is dropped.
  EXPECT_GE(flood.refused(), 500) << "the flooding client got silence, not refusals";
  EXPECT_LE(hostile.answered(), 2 * 256) << "a client that never unregisters was not cut off";
  EXPECT_LT(rss_most - rss_before, 50 * 1024) << "the server's memory grew with the flood";
  EXPECT_GT(processed_after, processed_before + 25) << "the stream stalled during the flood";
}

TEST(Dds, WithTwoServersTheOneThatHasTheStreamAnswers) {
  const std::string a = unique("two-a"), b = unique("two-b");
  InProcessServer sa({synthetic(a, 300, true)}, {}), sb({synthetic(b, 300, true)}, {});
  sa.pipeline->start();
  sb.pipeline->start();
  ASSERT_TRUE(wait_for([&] { return sb.pipeline->status()[0].size.width > 0; }, 10));
  net::Participant p;
  net::Client client(p);
  net::CommandData c;
  c.kind = net::CommandKind::AddTarget;
  c.stream_id = b;
  c.box = {650, 10, 50, 50};
  const auto r = client.call(c, 10);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->ok);
  EXPECT_TRUE(r->has_stream);
  EXPECT_NE(r->error.find("not inside"), std::string::npos)
      << "server a's 'unknown stream' must not win: " << r->error;
  c.box = {300, 200, 40, 40};
  const auto ok = client.call(c, 10);
  ASSERT_TRUE(ok.has_value());
  EXPECT_TRUE(ok->ok) << ok->error;
}

// A usage error of the client exits with 2, as docs/clients.md says.
TEST(Dds, ClientUsageErrorsExitWithTwo) {
  for (const char* args : {"remove synthetic abc", "watch", "no-such-command"}) {
    const std::string cmd = std::string(MOTIONTRACK_CLIENT_BIN) + " " + args + " > /dev/null 2>&1";
    const int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc)) << args;
    EXPECT_EQ(WEXITSTATUS(rc), 2) << args;
  }
  const int help =
      std::system((std::string(MOTIONTRACK_CLIENT_BIN) + " --help > /dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(help), 0);
}

// `streams --json` writes each stream's status in the gateway's encoding,
// one object a line: the same keys as the WebSocket's status list.
TEST(Dds, TheClientListsStreamsAsJsonInTheGatewaysEncoding) {
  const std::string id = unique("streams-json");
  InProcessServer server({synthetic(id, 300, true)}, {});
  server.pipeline->start();
  ASSERT_TRUE(wait_for([&] { return server.pipeline->status()[0].processed > 5; }, 20));
  const std::string cmd = std::string(MOTIONTRACK_CLIENT_BIN) + " --timeout 10 streams --json";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;)
    out.append(buf, n);
  ASSERT_EQ(::pclose(p), 0) << out;
  std::set<std::string> keys;
  const nlohmann::json blank = net::status_to_json(net::StatusData{});
  for (const auto& [k, v] : blank.items())
    keys.insert(k);
  bool found = false;
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    const auto j = nlohmann::json::parse(line);
    std::set<std::string> got;
    for (const auto& [k, v] : j.items())
      got.insert(k);
    EXPECT_EQ(got, keys) << line;
    if (j["id"] == id) {
      found = true;
      EXPECT_EQ(j["kind"], "synthetic") << line;
      EXPECT_EQ(j["uri"], "synthetic") << line;
    }
  }
  EXPECT_TRUE(found) << out;
}

// Waiting for frames that do not come sleeps; it does not spin a core.
TEST(Dds, WaitingForFramesSleeps) {
  net::Participant p;
  net::Client client(p, {}, "no-such-stream");
  rusage before{}, after{};
  getrusage(RUSAGE_SELF, &before);
  const auto frames = client.frames(1.0);
  getrusage(RUSAGE_SELF, &after);
  EXPECT_TRUE(frames.empty());
  const auto cpu_s = [](const rusage& r) {
    return double(r.ru_utime.tv_sec + r.ru_stime.tv_sec) +
           1e-6 * double(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
  };
  // The whole process (DDS's own threads included) over one second of waiting.
  EXPECT_LT(cpu_s(after) - cpu_s(before), 0.3);
}

TEST(Dds, AClientThatComesAndGoesAHundredTimesLeaksNothing) {
  const std::string id = unique("churn");
  InProcessServer server({synthetic(id, 300, true)}, {});
  server.pipeline->start();
  // Measured once the server is in its steady state (the scene built, frames flowing).
  ASSERT_TRUE(wait_for([&] { return server.pipeline->status()[0].processed > 10; }, 20));
  const auto cycle = [&] {
    net::Participant p;
    net::Client c(p, {}, id);
    c.streams(0.05);
  };
  for (int i = 0; i < 10; ++i) // warm-up: allocator pools, DDS's own caches
    cycle();
#ifdef MOTIONTRACK_ASAN
  // Under ASan the quarantine keeps freed memory resident: leaks are
  // LeakSanitizer's to find, here and again at exit.
  for (int i = 0; i < 100; ++i)
    cycle();
  EXPECT_EQ(__lsan_do_recoverable_leak_check(), 0) << "LeakSanitizer found a leak";
  return;
#endif
  const long before = rss_kib();
  for (int i = 0; i < 100; ++i)
    cycle();
  const long grown = rss_kib() - before;
  EXPECT_LT(grown, 8 * 1024) << "resident memory grew by " << grown << " KiB over 100 clients";
  std::printf("100 client cycles: resident memory %+ld KiB\n", grown);
}

TEST(Dds, ClientsNoticeWhenTheServerIsKilled) {
  // The real server in its own process, killed without a chance to say goodbye.
  const std::string id = unique("kill");
  const std::string cfg = test::scratch("dds_kill.yaml");
  std::ofstream(cfg) << "metrics:\n  enabled: false\ndetector:\n  kind: ncc\n"
                        "dds:\n  liveliness_s: 1\nserver:\n  log_interval_s: 0\n"
                        "streams:\n  - id: "
                     << id
                     << "\n    uri: synthetic\n    realtime: true\n"
                        "    loop: true\n    synthetic:\n      track_targets: true\n";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stdout);
    ::execl(MOTIONTRACK_SERVER_BIN, MOTIONTRACK_SERVER_BIN, "--config", cfg.c_str(), nullptr);
    std::_Exit(127);
  }
  net::QosParams qos;
  qos.liveliness_s = 1;
  net::Participant p;
  net::Client client(p, qos, id);
  const bool got = wait_for([&] { return !client.frames(0.1).empty(); }, 30);
  if (!got)
    ::kill(pid, SIGKILL), ::waitpid(pid, nullptr, 0);
  ASSERT_TRUE(got) << "no frames from the server";
  EXPECT_TRUE(client.server_alive());
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  EXPECT_TRUE(wait_for([&] { return !client.server_alive(); }, 10))
      << "liveliness was not lost after the server was killed";
}

TEST(Dds, OverlayDrawsEachFramesTracksOnTheSameVideo) {
  // A 30-frame video, the server tracking its targets over reliable DDS,
  // and `motiontrack-client overlay` writing the same video with boxes.
  const std::string dir = test::scratch("overlay");
  std::filesystem::create_directories(dir);
  SyntheticSceneParams sp;
  sp.frames = 30;
  const SyntheticScene scene(sp);
  const std::string video = dir + "/in.avi", out = dir + "/out.mp4", cfg = dir + "/server.yaml";
  ASSERT_TRUE(write_video(video, scene, 30));
  const std::string id = unique("overlay");
  const Box b = scene.truth(0)[0];
  std::ofstream(cfg)
      << "metrics:\n  enabled: false\nserver:\n  log_interval_s: 0\n"
         "detector:\n  kind: ncc\ndds:\n  reliable_tracks: true\n  track_history: 64\n"
         "  wait_for_readers_s: 20\n"
         "streams:\n  - id: "
      << id << "\n    uri: " << video << "\n    targets:\n      - box: [" << b.x << ", " << b.y
      << ", " << b.w << ", " << b.h << "]\n";
  const pid_t client = spawn({MOTIONTRACK_CLIENT_BIN, "--timeout", "5", "overlay", id, "--source",
                              video, "--out", out, "--reliable"});
  // The server waits for the overlay's reader before it starts (a frame
  // written before the match would be lost).
  const pid_t server = spawn({MOTIONTRACK_SERVER_BIN, "--config", cfg});
  int status = 0;
  ::waitpid(server, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  ::waitpid(client, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "overlay failed";

  cv::VideoCapture in(video), drawn(out);
  ASSERT_TRUE(drawn.isOpened());
  cv::Mat a, o;
  int frames = 0;
  double edge = 0, elsewhere = 0;
  while (in.read(a) && drawn.read(o)) {
    if (frames == 0) {
      // The box's top edge was drawn on; a patch far from every target was not.
      const cv::Rect top(int(b.x) + 4, int(std::lround(b.y)) - 1, int(b.w) - 8, 3);
      cv::Mat d;
      cv::absdiff(a(top), o(top), d);
      edge = cv::mean(d)[0] + cv::mean(d)[1] + cv::mean(d)[2];
      const cv::Rect calm(5, 5, 10, 3);
      cv::absdiff(a(calm), o(calm), d);
      elsewhere = cv::mean(d)[0] + cv::mean(d)[1] + cv::mean(d)[2];
    }
    ++frames;
  }
  EXPECT_EQ(frames, 30) << "one output frame per source frame";
  EXPECT_GT(edge, 3 * elsewhere + 30) << "the box is drawn where the track is";
  std::filesystem::remove_all(dir);
}

// A watcher stopped by SIGTERM (or Ctrl-C) deletes its participant before it
// exits, so the server drops its reader at once; a killed one would stay
// matched, and be sent to, until its lease ran out (10 s). With clients
// coming and going every second, that traffic was most of every other
// watcher's CPU (in the soak run).
TEST(Dds, AWatcherStoppedBySignalLeavesAtOnceAndExitsZero) {
  const std::string id = unique("leave");
  InProcessServer server({synthetic(id, 1000, true)}, {});
  server.pipeline->start();
  for (const int sig : {SIGTERM, SIGINT}) {
    const pid_t watcher = spawn({MOTIONTRACK_CLIENT_BIN, "--timeout", "10", "watch", id});
    ASSERT_TRUE(wait_for([&] { return server.publisher->frame_readers() == 1; }, 10))
        << "the watcher's reader was not matched";
    ::kill(watcher, sig);
    int status = 0;
    ASSERT_TRUE(wait_for([&] { return ::waitpid(watcher, &status, WNOHANG) == watcher; }, 3))
        << "the watcher did not stop on signal " << sig;
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "signal " << sig;
    EXPECT_TRUE(wait_for([&] { return server.publisher->frame_readers() == 0; }, 1.5))
        << "the watcher's reader was still matched after it left (signal " << sig << ")";
  }
}

TEST(Dds, WatchWritesMotAndARecordingThatReadBackToTheSameBoxes) {
  // A 30-frame video tracked by a server; one client records JSON lines,
  // another writes MOT lines; both read back (the MOT file with the
  // evaluator's own MOT reader) to the same boxes; the recording is then
  // replayed by overlay with no server running.
  const std::string dir = test::scratch("formats");
  std::filesystem::create_directories(dir);
  SyntheticSceneParams sp;
  sp.frames = 30;
  const SyntheticScene scene(sp);
  const std::string video = dir + "/in.avi", cfg = dir + "/server.yaml";
  const std::string rec = dir + "/tracks.jsonl", mot = dir + "/tracks.txt";
  ASSERT_TRUE(write_video(video, scene, 30));
  const std::string id = unique("formats");
  std::ofstream(cfg) << "metrics:\n  enabled: false\nserver:\n  log_interval_s: 0\n"
                        "detector:\n  kind: ncc\ndds:\n  reliable_tracks: true\n"
                        "  track_history: 64\n  wait_for_readers_s: 20\n"
                        "streams:\n  - id: "
                     << id << "\n    uri: " << video << "\n    targets:\n";
  {
    std::ofstream c(cfg, std::ios::app);
    for (const Box& b : scene.truth(0))
      c << "      - box: [" << b.x << ", " << b.y << ", " << b.w << ", " << b.h << "]\n";
  }
  const std::string bin = MOTIONTRACK_CLIENT_BIN;
  const pid_t recorder =
      spawn({bin, "--timeout", "5", "watch", id, "--reliable", "--out", rec, "-n", "30"});
  const pid_t mot_writer = spawn({bin, "--timeout", "5", "watch", id, "--reliable", "--format",
                                  "mot", "--out", mot, "-n", "30"});
  // A recording that cannot be written is an error, not a quiet exit 0.
  const pid_t full_writer =
      spawn({bin, "--timeout", "5", "watch", id, "--reliable", "--out", "/dev/full", "-n", "30"});
  std::this_thread::sleep_for(std::chrono::seconds(1)); // the readers matched (loopback)
  const pid_t server = spawn({MOTIONTRACK_SERVER_BIN, "--config", cfg});
  int status = 0;
  for (const pid_t p : {server, recorder, mot_writer}) {
    ::waitpid(p, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "pid " << p;
  }
  ::waitpid(full_writer, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 4)
      << "watch --out /dev/full: status " << status;

  std::map<int64_t, std::map<int, net::BoxF>> from_json; // frame_seq -> id -> box
  RecordingReader reader(rec);
  for (net::FrameData f; reader.next(f, id);)
    for (const auto& t : f.tracks)
      if (t.state != net::TrackState::Lost)
        from_json[f.frame_seq][t.track_id] = t.box;
  std::map<int64_t, std::map<int, Box>> from_mot;
  for (const eval::MotRecord& r : eval::read_mot_file(mot))
    from_mot[r.frame - 1][r.id] = r.box;
  ASSERT_GE(from_json.size(), 20u);
  ASSERT_GE(from_mot.size(), 20u);
  int compared = 0;
  for (const auto& [frame, tracks] : from_mot) {
    if (!from_json.count(frame))
      continue; // one reader joined a little later
    const auto& j = from_json.at(frame);
    ASSERT_EQ(tracks.size(), j.size()) << "frame " << frame;
    for (const auto& [tid, b] : tracks) {
      ASSERT_TRUE(j.count(tid)) << "frame " << frame << " id " << tid;
      const net::BoxF& o = j.at(tid);
      EXPECT_NEAR(b.x, o.x, 1e-3);
      EXPECT_NEAR(b.y, o.y, 1e-3);
      EXPECT_NEAR(b.w, o.w, 1e-3);
      EXPECT_NEAR(b.h, o.h, 1e-3);
      ++compared;
    }
  }
  EXPECT_GE(compared, 20 * int(scene.truth(0).size()));

  // The recording replays onto the video with no server (and no DDS).
  const std::string out = dir + "/replayed.mp4";
  const pid_t overlay =
      spawn({bin, "overlay", id, "--source", video, "--tracks", rec, "--out", out});
  ::waitpid(overlay, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "overlay --tracks failed";
  cv::VideoCapture drawn(out);
  int frames = 0;
  for (cv::Mat m; drawn.read(m);)
    ++frames;
  EXPECT_EQ(frames, int(from_json.size()));
  std::filesystem::remove_all(dir);
}

// Found by fuzz_recording_line: a number out of its field's range (an int
// of 3.3e110, a float of 1e300) was converted, which is undefined behaviour.
TEST(Dds, ARecordingWithNumbersOutOfRangeIsRefusedNotConverted) {
  const std::string frame = R"({"stream":"s","frame":1,"capture_ns":1,"publish_ns":2,"width":640,)"
                            R"("height":480,"ended":[ENDED],"tracks":[]})";
  for (const char* ended : {"3.3e110", "4294967296", "-1e300"}) {
    std::string line = frame;
    line.replace(line.find("ENDED"), 5, ended);
    EXPECT_THROW(frame_from_json(nlohmann::json::parse(line)), std::runtime_error) << ended;
  }
  const std::string box = R"({"stream":"s","frame":1,"capture_ns":1,"publish_ns":2,"width":640,)"
                          R"("height":480,"ended":[],"tracks":[{"id":1,"label":"","box":[1e300,)"
                          R"(0,1,1],"confidence":1,"state":"tracking","velocity":[0,0],)"
                          R"("predicted":[0,0,1,1],"search_region":[0,0,1,1]}]})";
  EXPECT_THROW(frame_from_json(nlohmann::json::parse(box)), std::runtime_error);
}

TEST(Dds, ARecordingThatIsNotOneIsRefusedWithItsLine) {
  const std::string file = test::scratch("badrec.jsonl");
  std::ofstream(file) << "\n{\"stream\": \"s\"}\n";
  RecordingReader reader(file);
  net::FrameData f;
  try {
    reader.next(f);
    FAIL() << "read a frame from a line that is not one";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(file + ":2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("frame"), std::string::npos) << e.what();
  }
  std::filesystem::remove(file);
}

} // namespace motiontrack
