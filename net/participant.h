// A DDS domain participant (Cyclone DDS), owner of every entity created
// through it: deleting it deletes them all. With no CYCLONEDDS_URI in the
// environment it uses MotionTrack's loopback-only configuration
// (configs/cyclonedds-loopback.xml), so nothing leaves 127.0.0.1 unless a
// network profile is asked for.
#pragma once

#include <cstdint>
#include <string>

#include "net/net_types.h"

namespace motiontrack::net {

class Participant {
public:
  // config: a Cyclone DDS XML file (or "" for the default described above).
  // Throws std::runtime_error naming the call and the DDS error, or the
  // security file that is missing.
  explicit Participant(const std::string& config = {}, uint32_t domain = 0,
                       const DdsSecurity& security = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  int32_t handle() const { return participant_; }
  // The configuration in use (the file, or the environment's CYCLONEDDS_URI).
  const std::string& config() const { return config_; }

private:
  int32_t participant_ = 0;
  std::string config_;
};

// What is wrong with a DDS Security setting, "" when nothing: an identity
// that is no file name, or the first of its six files that is missing.
// The configs call it where they are read, the participant before DDS.
std::string security_problem(const DdsSecurity& security);

// The loopback-only default configuration shipped in configs/.
std::string default_dds_config();

} // namespace motiontrack::net
