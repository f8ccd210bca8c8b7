// Internal to net/: DDS return codes turned into errors in one place, with
// the call site named.
#pragma once

#include <stdexcept>
#include <string>

#include <dds/dds.h>

namespace motiontrack::net {

inline dds_return_t check(dds_return_t rc, const char* what) {
  if (rc < 0)
    throw std::runtime_error(std::string("DDS: ") + what + " failed: " + dds_strretcode(rc));
  return rc;
}
inline dds_return_t check(dds_return_t rc, const std::string& what) {
  return check(rc, what.c_str());
}

// An owned QoS object.
struct Qos {
  Qos() : q(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(q); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* q;
};

} // namespace motiontrack::net
