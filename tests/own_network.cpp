// Linked into every test program that talks DDS or HTTP: before main (and
// before any thread), the process moves into a network namespace of its
// own with only a loopback interface, so that no other process on the
// machine (another test, a server someone left running, an unrelated DDS
// participant on the same domain) can reach its participants or ports,
// nor they it. The programs it starts inherit the namespace; the kernel
// removes it when the last of them exits.
//
// Needs CAP_SYS_ADMIN (root in CI). Without it the tests run on the
// machine's loopback, as before, and say so once on stderr; set
// MOTIONTRACK_TEST_SHARED_NETWORK=1 to stay there on purpose (to watch the
// traffic with tcpdump, say).
#include <net/if.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

bool bring_loopback_up() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    return false;
  ifreq req{};
  std::strncpy(req.ifr_name, "lo", IFNAMSIZ - 1);
  bool up = ::ioctl(fd, SIOCGIFFLAGS, &req) == 0;
  req.ifr_flags = short(req.ifr_flags | IFF_UP | IFF_RUNNING);
  up = up && ::ioctl(fd, SIOCSIFFLAGS, &req) == 0;
  ::close(fd);
  return up;
}

struct OwnNetwork {
  OwnNetwork() {
    const char* shared = std::getenv("MOTIONTRACK_TEST_SHARED_NETWORK");
    if (shared && *shared && std::strcmp(shared, "0") != 0)
      return;
    if (::unshare(CLONE_NEWNET) != 0) {
      std::fprintf(stderr,
                   "tests: on the machine's own loopback (a network namespace of their own "
                   "needs CAP_SYS_ADMIN: %s)\n",
                   std::strerror(errno));
      return;
    }
    if (!bring_loopback_up()) {
      std::fprintf(stderr, "tests: cannot bring up the loopback of their own namespace: %s\n",
                   std::strerror(errno));
      std::_Exit(70);
    }
  }
};

const OwnNetwork own_network;

} // namespace
