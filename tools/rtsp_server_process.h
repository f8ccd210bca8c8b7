// scripts/rtsp_server.py (GStreamer's RTSP server, from Debian) on
// 127.0.0.1 as a child process, for the RTSP tests and the camera
// benchmark: start() waits for it to listen, kill() ends it abruptly (a
// camera that dies), the destructor stops it. Header-only: the tests and
// motiontrack-bench both build it.
#pragma once

#include <csignal>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <netinet/in.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace motiontrack::tools {

// A port nothing listens on now (the kernel's choice of a free one).
inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

class RtspServerProcess {
public:
  // `source`: the script's source arguments ({"--images", DIR, ...} or
  // {"--file", MP4}); `script`: the path of scripts/rtsp_server.py.
  RtspServerProcess(std::string script, std::vector<std::string> source, int port)
      : script_(std::move(script)), source_(std::move(source)), port_(port) {}
  ~RtspServerProcess() { stop(SIGTERM); }
  RtspServerProcess(const RtspServerProcess&) = delete;
  RtspServerProcess& operator=(const RtspServerProcess&) = delete;

  std::string url() const { return "rtsp://127.0.0.1:" + std::to_string(port_) + "/stream"; }

  // Returns an empty string once the server listens, else what went wrong.
  std::string start() {
    int out[2];
    if (::pipe(out) != 0)
      return "pipe failed";
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, out[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&fa, out[0]);
    std::vector<std::string> args = {"/usr/bin/python3", script_, "--port", std::to_string(port_)};
    args.insert(args.end(), source_.begin(), source_.end());
    std::vector<char*> argv;
    for (auto& a : args)
      argv.push_back(a.data());
    argv.push_back(nullptr);
    const int rc = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ::close(out[1]);
    if (rc != 0) {
      ::close(out[0]);
      pid_ = -1;
      return "cannot run /usr/bin/python3 (scripts/install-deps.sh installs python3-gi)";
    }
    FILE* f = ::fdopen(out[0], "r");
    char line[256] = {0};
    const bool ready = std::fgets(line, sizeof line, f) && std::string(line).rfind("ready", 0) == 0;
    std::fclose(f);
    if (!ready) {
      stop(SIGKILL);
      return "rtsp_server.py did not start (is gir1.2-gst-rtsp-server-1.0 installed?)";
    }
    return {};
  }

  void kill() { stop(SIGKILL); }

  // The server process's CPU seconds so far (user + system), from /proc.
  double cpu_seconds() const {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/stat");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t close = text.rfind(')');
    if (pid_ <= 0 || close == std::string::npos)
      return 0;
    std::istringstream fields(text.substr(close + 2));
    std::string field;
    double ticks = 0;
    for (int i = 3; i <= 15 && fields >> field; ++i)
      if (i == 14 || i == 15) // utime, stime
        ticks += std::stod(field);
    return ticks / double(sysconf(_SC_CLK_TCK));
  }

private:
  void stop(int sig) {
    if (pid_ <= 0)
      return;
    ::kill(pid_, sig);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  std::string script_;
  std::vector<std::string> source_;
  int port_;
  pid_t pid_ = -1;
};

} // namespace motiontrack::tools
