// Programs a test runs: started with stdout and stderr in a log, waited for
// with a time limit, killed past it.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "tests/test_support.h"

namespace motiontrack::test {

// How a program ended: its exit code (-1 when killed or signalled) and
// what it wrote.
struct Ran {
  int code = -1;
  std::string out;
};

// Starts argv[0] (a path) with stdout and stderr written to log; its pid.
inline pid_t spawn_logged(std::vector<std::string> argv, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> args;
    for (auto& a : argv)
      args.push_back(a.data());
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    std::_Exit(127);
  }
  return pid;
}

// Waits up to timeout_s for pid to end (then kills it), and reads its log.
inline Ran finish(pid_t pid, const std::string& log, double timeout_s) {
  int status = 0;
  const bool ended = wait_for([&] { return ::waitpid(pid, &status, WNOHANG) == pid; }, timeout_s);
  if (!ended) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
  }
  std::ifstream in(log);
  Ran r;
  r.out.assign(std::istreambuf_iterator<char>(in), {});
  r.code = ended && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline Ran run_logged(std::vector<std::string> argv, const std::string& log, double timeout_s) {
  return finish(spawn_logged(std::move(argv), log), log, timeout_s);
}

} // namespace motiontrack::test
