// Across hosts: real servers, clients and the web gateway on the
// "hosts" of a lab of network namespaces (tests/net_lab.h), talking real
// Cyclone DDS over the network profile (configs/cyclonedds-network.xml).
// Every address is one the lab made; the lab is removed at the end of each
// test, a failed one too. Skipped with the reason where namespaces cannot
// be made (not root, no CAP_NET_ADMIN).
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "net/client.h"
#include "net/participant.h"
#include "tests/http_test_client.h"
#include "tests/net_lab.h"
#include "tests/test_support.h"

namespace motiontrack {
namespace {

using test::HostThread;
using test::NetLab;
using test::Ran;

const std::string kSource = MOTIONTRACK_SOURCE_DIR;
const std::string kNetwork = kSource + "/configs/cyclonedds-network.xml";
const std::string kLoopback = kSource + "/configs/cyclonedds-loopback.xml";

#define MT_REQUIRE_LAB(lab, name, hosts)                                                           \
  if (const std::string why = NetLab::unavailable(); !why.empty())                                 \
    GTEST_SKIP() << "no lab of hosts: " << why;                                                    \
  NetLab lab(name, hosts);                                                                         \
  ASSERT_TRUE(lab.ok()) << "scripts/netlab.sh up failed"

std::string tmp(const std::string& name) {
  return motiontrack::test::scratch("lab_" + name);
}

// A server config: one looping synthetic stream, NCC (the network is what
// is tested), DDS with the given profile on the given domain. A target the
// tests add stays until they remove it (never lost by coasting nor merged
// into another, and a camera that shakes but does not pan never carries
// it out of the frame), however slow the machine between two commands.
std::string server_config(const std::string& stream, const std::string& dds_xml, int domain,
                          const std::string& name = {}) {
  const std::string path = tmp(stream + ".yaml");
  std::filesystem::remove(tmp(stream + ".streams.yaml")); // no cameras of an earlier run
  std::ofstream(path) << "server:\n  exit_when_done: false\n  log_interval_s: 0\n"
                      << (name.empty() ? "" : "  name: " + name + "\n")
                      << "metrics:\n  enabled: false\n"
                      << "dds:\n  config: " << dds_xml << "\n  domain: " << domain << "\n"
                      << "detector:\n  kind: ncc\n"
                      << "tracker:\n  lost_after: 1000000000\n  merge_after: 0\n"
                      << "streams:\n  - id: " << stream << "\n    uri: synthetic\n"
                      << "    loop: true\n    synthetic:\n      targets: 1\n      pan_px: 0\n";
  return path;
}

// motiontrack-client on a host, to its end (killed after timeout_s).
Ran client_on(NetLab& lab, int host, const std::string& dds_xml, int domain,
              std::vector<std::string> args, double timeout_s = 20) {
  std::vector<std::string> argv = {MOTIONTRACK_CLIENT_BIN, "--domain", std::to_string(domain)};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string log = tmp("client.log");
  return test::finish(lab.spawn(host, argv, log, {"CYCLONEDDS_URI=file://" + dds_xml}), log,
                      timeout_s);
}

pid_t server_on(NetLab& lab, int host, const std::string& stream, const std::string& dds_xml,
                int domain, const std::string& name = {}) {
  return lab.spawn(
      host, {MOTIONTRACK_SERVER_BIN, "--config", server_config(stream, dds_xml, domain, name)},
      tmp(stream + ".log"));
}

pid_t gateway_on(NetLab& lab, int host, int port, const std::string& dds_xml, int domain) {
  return lab.spawn(host,
                   {MOTIONTRACK_WEB_BIN, "--port", std::to_string(port), "--domain",
                    std::to_string(domain), "--dds-config", dds_xml},
                   tmp("gateway.log"));
}

std::string http_on(HostThread& host, int port, const std::string& request) {
  return host.run([&] { return test::http_exchange(port, request); });
}

std::string get(const std::string& path) {
  return "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
}

std::string unique(const std::string& name) {
  return name + std::to_string(::getpid());
}

// The state of stream `id` in the gateway's GET /api/streams ("" when not
// listed). One status object: its keys come sorted, "id" before "state".
std::string gateway_state(HostThread& host, int port, const std::string& id) {
  const std::string page = http_on(host, port, get("/api/streams"));
  std::smatch m;
  const std::regex rx("\"id\":\"" + id + "\"[^}]*\"state\":\"([a-z ]+)\"");
  return std::regex_search(page, m, rx) ? m[1].str() : std::string();
}

} // namespace

// The default stays on the machine: a server on the loopback profile is
// seen from its own host, and not from another host on the same segment,
// whichever profile that host's client uses; its command goes unanswered.
TEST(Lab, TheLoopbackProfileIsUnreachableFromAnotherHost) {
  MT_REQUIRE_LAB(lab, "mtloop", 2);
  const std::string id = unique("loop");
  const int domain = 41;
  server_on(lab, 1, id, kLoopback, domain);
  Ran local;
  ASSERT_TRUE(test::wait_for(
      [&] {
        local = client_on(lab, 1, kLoopback, domain, {"--timeout", "5", "streams"});
        return local.out.find(id) != std::string::npos;
      },
      30))
      << "the server is not seen even on its own host: " << local.out;
  for (const std::string& profile : {kLoopback, kNetwork}) {
    const Ran remote = client_on(lab, 2, profile, domain, {"--timeout", "8", "streams"});
    EXPECT_EQ(remote.out.find(id), std::string::npos) << profile << ": " << remote.out;
    const Ran add =
        client_on(lab, 2, profile, domain, {"--timeout", "5", "add", id, "100,100,40,40"});
    EXPECT_NE(add.code, 0) << profile << ": a command reached the server: " << add.out;
  }
}

// Two servers on two hosts, a client and the gateway on a third, all on the
// network profile: every stream of both is listed, add and remove reach the
// server that has the stream, and the gateway shows both and commands them.
TEST(Lab, TwoServersOnTwoHostsAreListedAndCommandedFromAThird) {
  MT_REQUIRE_LAB(lab, "mttwo", 3);
  const std::string a = unique("a"), b = unique("b");
  const int domain = 42, port = 8090;
  server_on(lab, 1, a, kNetwork, domain);
  server_on(lab, 2, b, kNetwork, domain);
  Ran listed;
  ASSERT_TRUE(test::wait_for(
      [&] {
        listed = client_on(lab, 3, kNetwork, domain, {"--timeout", "5", "streams"});
        return listed.out.find(a) != std::string::npos && listed.out.find(b) != std::string::npos;
      },
      90)) // generous: the sanitized build starts its servers several times slower
      << "streams of both hosts not listed: " << listed.out;
  // Both up: every listing now names both, not only the first server heard.
  for (int i = 0; i < 5; ++i) {
    const Ran again = client_on(lab, 3, kNetwork, domain, {"--timeout", "5", "streams"});
    EXPECT_TRUE(again.out.find(a) != std::string::npos && again.out.find(b) != std::string::npos)
        << "listing " << i << " missed a server: " << again.out;
  }

  const Ran added = client_on(lab, 3, kNetwork, domain, {"add", b, "100,100,40,40"});
  ASSERT_EQ(added.code, 0) << added.out;
  const std::string track = std::regex_replace(added.out, std::regex(R"([^0-9])"), "");
  ASSERT_FALSE(track.empty()) << added.out;
  const Ran list = client_on(lab, 3, kNetwork, domain, {"list", b});
  EXPECT_EQ(list.code, 0) << list.out;
  EXPECT_NE(list.out.find(track + " "), std::string::npos) << list.out;
  const Ran removed = client_on(lab, 3, kNetwork, domain, {"remove", b, track});
  EXPECT_EQ(removed.code, 0) << removed.out;
  EXPECT_NE(removed.out.find("removed " + track), std::string::npos) << removed.out;

  gateway_on(lab, 3, port, kNetwork, domain);
  HostThread h3(lab.ns(3));
  ASSERT_TRUE(h3.ok());
  std::string page;
  EXPECT_TRUE(test::wait_for(
      [&] {
        page = http_on(h3, port, get("/api/streams"));
        return page.find("\"" + a + "\"") != std::string::npos &&
               page.find("\"" + b + "\"") != std::string::npos;
      },
      30))
      << "the gateway does not show both hosts' streams: " << page;
  const std::string body = R"({"x":120,"y":90,"w":40,"h":40,"label":"lab"})";
  const std::string post =
      http_on(h3, port,
              "POST /api/streams/" + a +
                  "/targets HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
                  "Content-Type: application/json\r\nContent-Length: " +
                  std::to_string(body.size()) + "\r\n\r\n" + body);
  EXPECT_NE(post.find("201"), std::string::npos) << post;
}

// A host cut off from the segment is reported "server lost" by a client
// and by the gateway that stay up throughout, and shows live again when it
// is plugged back in, with nothing restarted; the same when its server is
// killed and started again. (Plugged back within Cyclone's
// participant lease, 10 s, the server's writers simply come alive again;
// a server restarted after a longer cut is found anew by its announcement.)
TEST(Lab, ACutOffHostIsLostAndComesBackWithoutRestartingAnything) {
  MT_REQUIRE_LAB(lab, "mtcut", 3);
  const std::string id = unique("cut");
  const int domain = 43, port = 8091;
  pid_t server = server_on(lab, 1, id, kNetwork, domain);
  gateway_on(lab, 3, port, kNetwork, domain);
  HostThread h2(lab.ns(2)), h3(lab.ns(3));
  ASSERT_TRUE(h2.ok() && h3.ok());
  // The test's own client, on h2: made, used and destroyed on h2's thread.
  struct Watcher {
    explicit Watcher(int domain) : participant(kNetwork, uint32_t(domain)) {}
    net::Participant participant;
    net::Client client{participant, {}, ""};
  };
  std::unique_ptr<Watcher> w = h2.run([&] { return std::make_unique<Watcher>(domain); });
  const auto client_state = [&] {
    return h2.run([&] {
      std::string state;
      for (const auto& s : w->client.streams(0.2))
        if (s.stream_id == id)
          state = s.state;
      return state;
    });
  };
  const auto gateway_state = [&] { return motiontrack::gateway_state(h3, port, id); };
  ASSERT_TRUE(test::wait_for([&] { return client_state() == "live"; }, 40)) << client_state();
  ASSERT_TRUE(test::wait_for([&] { return gateway_state() == "live"; }, 30))
      << http_on(h3, port, get("/api/streams"));

  lab.link(1, false);
  const auto cut = std::chrono::steady_clock::now();
  // The liveliness lease is 2 s (dds.liveliness_s): lost within it and a margin.
  EXPECT_TRUE(test::wait_for([&] { return client_state() == "server lost"; }, 6)) << client_state();
  const double lost_after =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - cut).count();
  EXPECT_TRUE(test::wait_for([&] { return gateway_state() == "server lost"; }, 6))
      << gateway_state();
  std::printf("cut off: the client reported \"server lost\" after %.1f s\n", lost_after);

  lab.link(1, true);
  EXPECT_TRUE(test::wait_for([&] { return client_state() == "live"; }, 15)) << client_state();
  EXPECT_TRUE(test::wait_for([&] { return gateway_state() == "live"; }, 15)) << gateway_state();

  // The host's server dies and is started again: lost, then live.
  NetLab::stop(server, SIGKILL);
  EXPECT_TRUE(test::wait_for([&] { return client_state() == "server lost"; }, 6)) << client_state();
  server = server_on(lab, 1, id, kNetwork, domain);
  EXPECT_TRUE(test::wait_for([&] { return client_state() == "live"; }, 20)) << client_state();
  EXPECT_TRUE(test::wait_for([&] { return gateway_state() == "live"; }, 20)) << gateway_state();
  h2.run([&] {
    w.reset();
    return 0;
  });
}

// Cameras at runtime across hosts: the host of a
// camera's server dies; the operator adds the camera, under the same id, to
// a server on another host, from a third, and the gateway that stayed up
// shows it live again: nothing restarted, no config edited.
TEST(Lab, ACameraMovesFromADeadHostToALiveOneWithoutARestart) {
  MT_REQUIRE_LAB(lab, "mtmove", 3);
  const std::string cam = unique("moving"), other = unique("other"), b = unique("server-b");
  const int domain = 44, port = 8092;
  server_on(lab, 1, cam, kNetwork, domain);
  server_on(lab, 2, other, kNetwork, domain, b);
  gateway_on(lab, 3, port, kNetwork, domain);
  HostThread h3(lab.ns(3));
  ASSERT_TRUE(h3.ok());
  ASSERT_TRUE(test::wait_for(
      [&] {
        return gateway_state(h3, port, cam) == "live" && gateway_state(h3, port, other) == "live";
      },
      90))
      << http_on(h3, port, get("/api/streams"));

  lab.link(1, false); // host 1 is gone
  EXPECT_TRUE(test::wait_for([&] { return gateway_state(h3, port, cam) == "server lost"; }, 10))
      << gateway_state(h3, port, cam);
  const auto asked = std::chrono::steady_clock::now();
  const Ran moved =
      client_on(lab, 3, kNetwork, domain, {"--timeout", "10", "add-stream", b, cam, "synthetic"});
  ASSERT_EQ(moved.code, 0) << moved.out;
  EXPECT_NE(moved.out.find("added on server " + b), std::string::npos) << moved.out;
  EXPECT_TRUE(test::wait_for([&] { return gateway_state(h3, port, cam) == "live"; }, 30))
      << "the moved camera is not live again: " << gateway_state(h3, port, cam);
  std::printf("moved: live again in the gateway %.1f s after add-stream was run\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count());
  const Ran listed = client_on(lab, 3, kNetwork, domain, {"--timeout", "5", "streams"});
  EXPECT_NE(listed.out.find(cam + " live"), std::string::npos) << listed.out;
  EXPECT_NE(listed.out.find(other + " live"), std::string::npos) << listed.out;
}

// A standby that takes over: the primary's host is cut
// off; the standby, which followed the primary's tracks without decoding,
// opens the camera and publishes the stream under the same stream id and
// the same track ids; the gateway lists one stream throughout. When the
// host comes back, the primary is read again (exclusive ownership) and
// the standby hands the stream back.
TEST(Lab, AStandbyTakesOverACameraWhoseHostDiesAndHandsItBack) {
  MT_REQUIRE_LAB(lab, "mtstby", 3);
  const std::string cam = unique("guarded");
  const int domain = 45, port = 8093;
  const auto config = [&](const std::string& file, bool standby) {
    const std::string path = tmp(file);
    std::filesystem::remove(tmp(file.substr(0, file.size() - 5) + ".streams.yaml"));
    std::ofstream(path) << "server:\n  exit_when_done: false\n  log_interval_s: 0\n"
                        << "metrics:\n  enabled: false\n"
                        << "dds:\n  config: " << kNetwork << "\n  domain: " << domain << "\n"
                        << "detector:\n  kind: ncc\n"
                        << "streams:\n  - id: " << cam << "\n    uri: synthetic\n"
                        << "    loop: true\n    realtime: true\n    standby: "
                        << (standby ? "true" : "false")
                        << "\n    synthetic:\n      targets: 2\n      pan_px: 0\n"
                        << "      shake_px: 0\n      target_speed: 0.5\n";
    return path;
  };
  lab.spawn(1, {MOTIONTRACK_SERVER_BIN, "--config", config("primary.yaml", false)},
            tmp("primary.log"));
  lab.spawn(2, {MOTIONTRACK_SERVER_BIN, "--config", config("standby.yaml", true)},
            tmp("standby.log"));
  gateway_on(lab, 3, port, kNetwork, domain);
  HostThread h3(lab.ns(3));
  ASSERT_TRUE(h3.ok());
  struct Watcher {
    Watcher(int domain, const std::string& cam) : participant(kNetwork, uint32_t(domain)) {
      client = std::make_unique<net::Client>(participant, net::QosParams{}, cam);
    }
    net::Participant participant;
    std::unique_ptr<net::Client> client;
  };
  std::unique_ptr<Watcher> w = h3.run([&] { return std::make_unique<Watcher>(domain, cam); });
  // Frames of the stream for `seconds`, with the time each arrived.
  using Clock = std::chrono::steady_clock;
  struct Seen {
    Clock::time_point at;
    net::FrameData frame;
  };
  const auto watch = [&](double seconds) {
    return h3.run([&] {
      std::vector<Seen> seen;
      const auto until = Clock::now() + std::chrono::duration<double>(seconds);
      while (Clock::now() < until)
        for (auto& f : w->client->frames(0.1))
          seen.push_back({Clock::now(), std::move(f)});
      return seen;
    });
  };
  ASSERT_TRUE(test::wait_for([&] { return gateway_state(h3, port, cam) == "live"; }, 90))
      << http_on(h3, port, get("/api/streams"));
  std::vector<Seen> before = watch(2);
  ASSERT_GT(before.size(), 10u) << "the primary's frames do not arrive";
  std::set<int> ids_before;
  for (const auto& t : before.back().frame.tracks)
    ids_before.insert(t.track_id);
  ASSERT_FALSE(ids_before.empty());

  lab.link(1, false); // the primary's host dies
  const auto cut = Clock::now();
  const std::vector<Seen> after = watch(12);
  ASSERT_FALSE(after.empty()) << "the standby never published the stream";
  // The first frame more than the primary's last seconds after the cut.
  const Seen* first = nullptr;
  for (const auto& s : after)
    if (s.at - cut > std::chrono::milliseconds(500) || s.frame.frame_seq < 25) {
      first = &s;
      break;
    }
  ASSERT_NE(first, nullptr);
  const double failover = std::chrono::duration<double>(first->at - cut).count();
  std::set<int> ids_after;
  for (const auto& t : first->frame.tracks)
    ids_after.insert(t.track_id);
  EXPECT_EQ(ids_after, ids_before) << "the standby kept the primary's track ids";
  EXPECT_LT(failover, 8.0) << "within the lease (2 s), the watch (0.1 s) and the camera's open";
  std::printf("failover: the standby's first frame %.2f s after the primary's host was cut off\n",
              failover);
  const std::string page = http_on(h3, port, get("/api/streams"));
  EXPECT_EQ(gateway_state(h3, port, cam), "live") << page;
  size_t listed = 0;
  for (size_t at = page.find("\"" + cam + "\""); at != std::string::npos;
       at = page.find("\"" + cam + "\"", at + 1))
    ++listed;
  EXPECT_EQ(listed, 1u) << "one stream in the gateway: " << page;

  lab.link(1, true); // the primary comes back: read again, and the standby hands back
  EXPECT_TRUE(test::wait_for(
      [&] {
        std::ifstream in(tmp("standby.log"));
        const std::string log((std::istreambuf_iterator<char>(in)), {});
        return log.find("handing it back") != std::string::npos;
      },
      30))
      << "the standby did not hand the stream back";
  watch(3); // what the reader holds from before the hand-back
  const std::vector<Seen> back = watch(4);
  // No duplicates: one writer's frames, their numbers only ever growing (the
  // standby's own numbering started again at 0 when it took over).
  ASSERT_GT(back.size(), 40u);
  size_t out_of_order = 0;
  for (size_t i = 1; i < back.size(); ++i)
    out_of_order += back[i].frame.frame_seq <= back[i - 1].frame.frame_seq;
  EXPECT_EQ(out_of_order, 0u) << "frames of both servers reach the reader";
  EXPECT_LT(double(back.size()) / 4.0, 32.0) << "the camera's 25 fps, not two servers' 50";
  std::printf("handed back: %.1f frames/s, from one server\n", double(back.size()) / 4.0);
  h3.run([&] {
    w.reset();
    return 0;
  });
}

} // namespace motiontrack
