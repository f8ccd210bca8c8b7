// A lab of hosts for the tests across machines: network
// namespaces joined by a bridge, made by scripts/netlab.sh, removed by the
// destructor (and by the next lab of the same name, if a crash left one).
// Programs run on a host as child processes (`ip netns exec`); the test's
// own DDS participants and HTTP requests run on a HostThread, a thread that
// has entered the host's namespace, so every socket it and Cyclone's
// threads (created from it) open is the host's. Nothing reaches any other
// network: the lab's addresses exist only inside it.
#pragma once

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "tests/child_process.h"

namespace motiontrack::test {

inline std::string netlab_script() {
  return std::string(MOTIONTRACK_SOURCE_DIR) + "/scripts/netlab.sh";
}

// The output of a shell command, or "" when it failed.
inline std::string shell(const std::string& cmd) {
  std::string out;
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char buf[256];
    while (size_t n = std::fread(buf, 1, sizeof buf, p))
      out.append(buf, n);
    if (::pclose(p) != 0)
      return {};
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' '))
    out.pop_back();
  return out;
}

class NetLab {
public:
  // Why a lab cannot be made here ("" when it can): not root, no iproute2,
  // or namespaces not permitted (a container without CAP_NET_ADMIN).
  static std::string unavailable() {
    if (::geteuid() != 0)
      return "network namespaces need root (CAP_NET_ADMIN)";
    if (std::system((netlab_script() + " check > /dev/null 2>&1").c_str()) != 0)
      return "network namespaces cannot be created here (scripts/netlab.sh check)";
    return {};
  }

  // `prefix` (at most 5 characters) and three of this process's id: two
  // suites on one machine (a busy machine's) never share a lab.
  NetLab(const std::string& prefix, int hosts) : name_(own_name(prefix)) {
    std::system((netlab_script() + " down " + name_ + " > /dev/null 2>&1").c_str());
    ok_ =
        std::system((netlab_script() + " up " + name_ + " " + std::to_string(hosts)).c_str()) == 0;
  }
  ~NetLab() {
    for (const pid_t pid : children_)
      if (::kill(pid, SIGKILL) == 0)
        ::waitpid(pid, nullptr, 0);
    std::system((netlab_script() + " down " + name_ + " > /dev/null 2>&1").c_str());
  }
  static std::string own_name(const std::string& prefix) {
    static constexpr char kDigits[] = "0123456789abcdefghijklmnopqrstuvwxyz";
    unsigned id = unsigned(::getpid()) % (36 * 36 * 36);
    std::string suffix(3, '0');
    for (int i = 2; i >= 0; --i, id /= 36)
      suffix[size_t(i)] = kDigits[id % 36];
    return prefix.substr(0, 5) + suffix;
  }
  NetLab(const NetLab&) = delete;
  NetLab& operator=(const NetLab&) = delete;

  bool ok() const { return ok_; }
  const std::string& name() const { return name_; }
  std::string ns(int host) const { return name_ + "-h" + std::to_string(host); }
  std::string address(int host) const {
    return shell(netlab_script() + " addr " + name_ + " " + std::to_string(host));
  }
  // Plugs a host's cable out (false) or in (true).
  void link(int host, bool up) {
    std::system(
        (netlab_script() + " link " + name_ + " " + std::to_string(host) + (up ? " up" : " down"))
            .c_str());
  }

  // Runs argv on the host, stdout and stderr to log; returns its pid (the
  // destructor kills what is still running).
  pid_t spawn(int host, const std::vector<std::string>& argv, const std::string& log,
              const std::vector<std::string>& env = {}) {
    std::vector<std::string> all = {"/usr/sbin/ip", "netns", "exec", ns(host), "/usr/bin/env"};
    all.insert(all.end(), env.begin(), env.end());
    all.insert(all.end(), argv.begin(), argv.end());
    const pid_t pid = spawn_logged(std::move(all), log);
    children_.push_back(pid);
    return pid;
  }
  // SIGKILL (a host that dies) or SIGTERM; waits for it.
  static int stop(pid_t pid, int sig = SIGTERM) {
    ::kill(pid, sig);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return status;
  }

private:
  std::string name_;
  bool ok_ = false;
  std::vector<pid_t> children_;
};

// A thread inside one host's network namespace; run() executes a task on
// it and returns the task's result. Objects made in a task (a DDS
// participant, a client) belong to that thread: use them only in later
// tasks of the same HostThread, and destroy them in one.
class HostThread {
public:
  explicit HostThread(const std::string& ns) {
    std::promise<bool> entered;
    auto entered_f = entered.get_future();
    thread_ = std::thread([this, ns, &entered] {
      const int fd = ::open(("/var/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
      const bool ok = fd >= 0 && ::setns(fd, CLONE_NEWNET) == 0;
      if (fd >= 0)
        ::close(fd);
      entered.set_value(ok);
      loop();
    });
    ok_ = entered_f.get();
  }
  ~HostThread() {
    post({});
    thread_.join();
  }
  bool ok() const { return ok_; }

  template <typename F> auto run(F f) -> decltype(f()) {
    using R = decltype(f());
    auto task = std::make_shared<std::packaged_task<R()>>(std::move(f));
    auto result = task->get_future();
    post([task] { (*task)(); });
    return result.get();
  }

private:
  void post(std::function<void()> task) {
    {
      std::lock_guard lock(mu_);
      tasks_.push_back(std::move(task));
    }
    cv_.notify_one();
  }
  void loop() {
    for (;;) {
      std::function<void()> task;
      {
        std::unique_lock lock(mu_);
        cv_.wait(lock, [&] { return !tasks_.empty(); });
        task = std::move(tasks_.front());
        tasks_.pop_front();
      }
      if (!task)
        return;
      task();
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  std::thread thread_;
  bool ok_ = false;
};

} // namespace motiontrack::test
