// DDS Security end to end: the files of scripts/make-dds-security.sh
// (openssl), a real server and real clients with Cyclone DDS's security
// plugins, on the loopback profile and a domain of this test's own.
// Skipped with the reason when openssl or the plugins are missing.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/net_lab.h" // shell()
#include "tests/test_support.h"

namespace motiontrack {
namespace {

using test::Ran;

namespace fs = std::filesystem;
const std::string kSource = MOTIONTRACK_SOURCE_DIR;
constexpr int kDomain = 63;

// A program to its end, stdout and stderr together (killed after timeout_s).
Ran run(std::vector<std::string> argv, double timeout_s = 30) {
  return test::run_logged(std::move(argv), motiontrack::test::scratch("sec_run.log"), timeout_s);
}

// motiontrack-client with an identity of a security folder ("" dir: none).
Ran client(const std::string& dir, const std::string& identity, std::vector<std::string> args) {
  std::vector<std::string> argv = {MOTIONTRACK_CLIENT_BIN, "--domain", std::to_string(kDomain)};
  if (!dir.empty())
    argv.insert(argv.end(), {"--security", dir, "--identity", identity});
  argv.insert(argv.end(), args.begin(), args.end());
  return run(argv);
}

class Security : public testing::Test {
protected:
  void SetUp() override {
    if (test::shell("command -v openssl").empty())
      GTEST_SKIP() << "openssl not found (scripts/install-deps.sh installs it)";
    root_ = motiontrack::test::scratch("sec");
    fs::remove_all(root_);
    const std::string make = kSource + "/scripts/make-dds-security.sh ";
    ASSERT_EQ(std::system((make + root_ + "/site > /dev/null").c_str()), 0);
    ASSERT_EQ(std::system((make + root_ + "/other > /dev/null").c_str()), 0); // another CA
    const std::string config = root_ + "/server.yaml";
    std::ofstream(config) << "server:\n  exit_when_done: false\n  log_interval_s: 0\n"
                          << "metrics:\n  enabled: false\n"
                          << "dds:\n  domain: " << kDomain << "\n  security:\n    dir: site\n"
                          << "detector:\n  kind: ncc\n"
                          << "streams:\n  - id: " << stream_ << "\n    uri: synthetic\n"
                          << "    loop: true\n    synthetic:\n      targets: 1\n";
    server_log_ = root_ + "/server.log";
    server_ = test::spawn_logged({MOTIONTRACK_SERVER_BIN, "--config", config}, server_log_);
  }
  void TearDown() override {
    if (server_ > 0) {
      ::kill(server_, SIGTERM);
      ::waitpid(server_, nullptr, 0);
    }
    fs::remove_all(root_);
  }
  std::string site() const { return root_ + "/site"; }

  std::string root_, server_log_;
  const std::string stream_ = "sec" + std::to_string(::getpid());
  pid_t server_ = -1;
};

// The folder handed to the programs holds no CA's private key (with one,
// anyone could mint identities and permissions): those go to a folder of
// their own beside it. The permissions last as long as asked.
TEST_F(Security, TheHandedFolderHoldsNoCaKeyAndThePermissionsLastTheDaysAsked) {
  for (const auto& e : fs::directory_iterator(site()))
    EXPECT_EQ(e.path().filename().string().find("_ca.key"), std::string::npos) << e.path();
  EXPECT_TRUE(fs::exists(site() + ".ca/identity_ca.key.pem"));
  EXPECT_TRUE(fs::exists(site() + ".ca/permissions_ca.key.pem"));
  const std::string short_lived = root_ + "/short";
  ASSERT_EQ(
      std::system(
          (kSource + "/scripts/make-dds-security.sh " + short_lived + " 30 > /dev/null").c_str()),
      0);
  const std::string in_30_days = test::shell("date -u -d '+30 days' +%Y-%m-%d");
  const std::string permissions = test::shell("cat " + short_lived + "/permissions.xml");
  ASSERT_FALSE(in_30_days.empty());
  EXPECT_NE(permissions.find("<not_after>" + in_30_days.substr(0, 10)), std::string::npos)
      << "the permissions do not end in 30 days (" << in_30_days << ")";
}

TEST_F(Security, AnOperatorCommandsAViewerOnlyWatchesAndStrangersSeeNothing) {
  // The operator: sees the stream, adds a target, finds it in the list.
  Ran listed;
  ASSERT_TRUE(test::wait_for(
      [&] {
        listed = client(site(), "operator", {"--timeout", "5", "streams"});
        return listed.out.find(stream_) != std::string::npos;
      },
      30))
      << listed.out << "\nserver log: " << test::shell("cat " + server_log_);
  const Ran added = client(site(), "operator", {"add", stream_, "100,100,40,40"});
  ASSERT_EQ(added.code, 0) << added.out;

  // The viewer: reads tracks; its command is refused by DDS itself (its
  // permissions grant no Command), so it never reaches the server.
  const Ran watched = client(site(), "viewer", {"watch", "-n", "3", stream_});
  EXPECT_EQ(watched.code, 0) << watched.out;
  EXPECT_NE(watched.out.find(stream_ + " frame"), std::string::npos) << watched.out;
  const Ran refused = client(site(), "viewer", {"add", stream_, "200,200,40,40"});
  EXPECT_NE(refused.code, 0) << refused.out;
  EXPECT_NE(refused.out.find("Not Allowed By Security"), std::string::npos) << refused.out;
  const Ran targets = client(site(), "operator", {"list", stream_});
  EXPECT_EQ(targets.code, 0) << targets.out;
  EXPECT_EQ(targets.out.find("200,200"), std::string::npos) << "the viewer's target exists";

  // A participant without a certificate sees nothing and commands nothing.
  const Ran plain = client("", "", {"--timeout", "5", "streams"});
  EXPECT_NE(plain.code, 0);
  EXPECT_EQ(plain.out.find(stream_), std::string::npos) << plain.out;
  // Another CA's operator: the handshake fails, nothing is seen.
  const Ran stranger = client(root_ + "/other", "operator", {"--timeout", "5", "streams"});
  EXPECT_NE(stranger.code, 0);
  EXPECT_EQ(stranger.out.find(stream_), std::string::npos) << stranger.out;
  // Another CA's certificate with this site's documents: refused at once.
  const std::string mixed = root_ + "/mixed";
  fs::create_directories(mixed);
  for (const char* f :
       {"identity_ca.pem", "permissions_ca.pem", "governance.p7s", "permissions.p7s"})
    fs::copy_file(site() + "/" + f, mixed + "/" + f);
  for (const char* f : {"operator.cert.pem", "operator.key.pem"})
    fs::copy_file(root_ + "/other/" + f, mixed + "/" + f);
  const Ran forged = client(mixed, "operator", {"--timeout", "5", "streams"});
  EXPECT_NE(forged.code, 0);
  EXPECT_NE(forged.out.find("certificate"), std::string::npos) << forged.out;
}

} // namespace
} // namespace motiontrack
