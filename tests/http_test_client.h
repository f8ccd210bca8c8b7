// A raw HTTP client for the tests of the HTTP endpoints (/metrics, the web
// gateway): no library between the test and the bytes on the socket.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>

namespace motiontrack::test {

// A TCP connection to 127.0.0.1:port, or -1.
// From another loopback address when `from` is given ("127.0.0.2"): the
// gateway sees another client.
inline int connect_loopback(int port, const char* from = nullptr) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (from) {
    sockaddr_in self{};
    self.sin_family = AF_INET;
    ::inet_pton(AF_INET, from, &self.sin_addr);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&self), sizeof self) != 0) {
      ::close(fd);
      return -1;
    }
  }
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// One HTTP exchange over a plain socket to 127.0.0.1:port: the request
// exactly as given (so the test, not a client library, decides what the
// path looks like), and the whole response, headers included ("" when the
// connection is refused).
inline std::string http_exchange(int port, const std::string& request, const char* from = nullptr) {
  const int fd = connect_loopback(port, from);
  if (fd < 0)
    return {};
  for (size_t sent = 0; sent < request.size();) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0)
      break;
    sent += size_t(n);
  }
  std::string out;
  char buf[8192];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;)
    out.append(buf, size_t(n));
  ::close(fd);
  return out;
}

} // namespace motiontrack::test
