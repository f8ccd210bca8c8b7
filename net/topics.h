// Internal to net/: topic names, the topics of a participant, and the QoS
// of each kind of endpoint, written once for writers and readers alike.
#pragma once

#include <stdexcept>
#include <string>

#include <dds/dds.h>

#include "motiontrack.h"
#include "net/dds_check.h"
#include "net/net_types.h"

namespace motiontrack::net {

struct Topics {
  dds_entity_t frames, tracks, motion, status, commands, replies;
};

// One topic. A participant creates only those it uses: under DDS Security
// creating a topic is itself checked against the participant's
// permissions (a viewer may not create Command).
enum class TopicKind { Frames, Tracks, Motion, Status, Commands, Replies };

inline dds_entity_t create_topic(dds_entity_t participant, TopicKind k) {
  const auto make = [&](const dds_topic_descriptor_t* d, const char* name) {
    return check(dds_create_topic(participant, d, name, nullptr, nullptr),
                 std::string("create topic ") + name);
  };
  switch (k) {
  case TopicKind::Frames:
    return make(&motiontrack_wire_FrameTracks_desc, "motiontrack/FrameTracks");
  case TopicKind::Tracks:
    return make(&motiontrack_wire_Track_desc, "motiontrack/Track");
  case TopicKind::Motion:
    return make(&motiontrack_wire_CameraMotion_desc, "motiontrack/CameraMotion");
  case TopicKind::Status:
    return make(&motiontrack_wire_StreamStatus_desc, "motiontrack/StreamStatus");
  case TopicKind::Commands:
    return make(&motiontrack_wire_Command_desc, "motiontrack/Command");
  case TopicKind::Replies:
    return make(&motiontrack_wire_CommandReply_desc, "motiontrack/CommandReply");
  }
  throw std::logic_error("unknown topic kind");
}

// Every topic (a server's publisher and command server use them all).
inline Topics create_topics(dds_entity_t participant) {
  Topics t{};
  t.frames = create_topic(participant, TopicKind::Frames);
  t.tracks = create_topic(participant, TopicKind::Tracks);
  t.motion = create_topic(participant, TopicKind::Motion);
  t.status = create_topic(participant, TopicKind::Status);
  t.commands = create_topic(participant, TopicKind::Commands);
  t.replies = create_topic(participant, TopicKind::Replies);
  return t;
}

inline dds_duration_t seconds(double s) {
  return dds_duration_t(s * 1e9);
}

// Tracks and frames: overlays want the freshest, so best-effort keep-last
// (reliable keep-last as an option: nothing lost on a good network, and a
// slow reader still cannot block the writer); a deadline, so that a
// reader notices a stream that stopped; automatic liveliness, so that it
// notices a server that died.
inline void track_qos(dds_qos_t* q, const QosParams& p) {
  dds_qset_reliability(
      q, p.reliable_tracks ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, p.track_history);
  dds_qset_deadline(q, seconds(p.deadline_s));
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, seconds(p.liveliness_s));
  // Exclusive on both sides (readers and writers must agree to match): a
  // standby's samples are read only while its primary is not alive.
  dds_qset_ownership(q, DDS_OWNERSHIP_EXCLUSIVE);
}

// Status: every reader, late joiners too, gets each stream's current status.
inline void status_qos(dds_qos_t* q, const QosParams& p) {
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, seconds(1));
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, seconds(p.liveliness_s));
  dds_qset_ownership(q, DDS_OWNERSHIP_EXCLUSIVE);
}

// What a writer of an exclusively owned topic adds: its strength.
inline void writer_strength(dds_qos_t* q, const QosParams& p) {
  dds_qset_ownership_strength(q, p.ownership_strength);
}

// Commands and replies: reliable, none lost, none kept for late joiners.
inline void command_qos(dds_qos_t* q) {
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, seconds(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 64);
}

} // namespace motiontrack::net
