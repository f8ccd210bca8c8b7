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

// One DDS entity (reader, writer, topic, waitset...), deleted with its
// owner. Deleting an entity deletes its children too (a reader's
// conditions), and a participant deletes everything made through it.
class Entity {
public:
  Entity() = default;
  explicit Entity(dds_entity_t e) : e_(e) {}
  ~Entity() { reset(); }
  Entity(Entity&& o) noexcept : e_(o.e_) { o.e_ = 0; }
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      e_ = o.e_;
      o.e_ = 0;
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  // An error only when the participant went first and took it along.
  void reset() {
    if (e_ > 0)
      dds_delete(e_);
    e_ = 0;
  }
  dds_entity_t get() const { return e_; }
  explicit operator bool() const { return e_ > 0; }

private:
  dds_entity_t e_ = 0;
};

// Up to N samples taken from a reader on loan; the loan goes back when
// this does, on every path (an exception in the caller's loop too).
template <typename Sample, int N> class Taken {
public:
  explicit Taken(dds_entity_t reader) : reader_(reader) {
    n_ = dds_take(reader_, samples_, infos_, N, N);
  }
  ~Taken() {
    if (n_ > 0)
      dds_return_loan(reader_, samples_, n_);
  }
  Taken(const Taken&) = delete;
  Taken& operator=(const Taken&) = delete;
  int size() const { return n_ > 0 ? n_ : 0; }
  const Sample& operator[](int i) const { return *static_cast<const Sample*>(samples_[i]); }
  const dds_sample_info_t& info(int i) const { return infos_[i]; }

private:
  dds_entity_t reader_;
  void* samples_[N] = {nullptr};
  dds_sample_info_t infos_[N];
  int n_ = 0;
};

} // namespace motiontrack::net
