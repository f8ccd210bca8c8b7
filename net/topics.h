// Internal to net/: topic names, the topics of a participant, and the QoS
// of each kind of endpoint, written once for writers and readers alike.
#pragma once

#include <dds/dds.h>

#include "motiontrack.h"
#include "net/dds_check.h"
#include "net/net_types.h"

namespace motiontrack::net {

struct Topics {
  dds_entity_t frames, tracks, motion, status, commands, replies;
};

inline Topics create_topics(dds_entity_t participant) {
  Topics t{};
  t.frames = check(dds_create_topic(participant, &motiontrack_wire_FrameTracks_desc,
                                    "motiontrack/FrameTracks", nullptr, nullptr),
                   "create topic FrameTracks");
  t.tracks = check(dds_create_topic(participant, &motiontrack_wire_Track_desc, "motiontrack/Track",
                                    nullptr, nullptr),
                   "create topic Track");
  t.motion = check(dds_create_topic(participant, &motiontrack_wire_CameraMotion_desc,
                                    "motiontrack/CameraMotion", nullptr, nullptr),
                   "create topic CameraMotion");
  t.status = check(dds_create_topic(participant, &motiontrack_wire_StreamStatus_desc,
                                    "motiontrack/StreamStatus", nullptr, nullptr),
                   "create topic StreamStatus");
  t.commands = check(dds_create_topic(participant, &motiontrack_wire_Command_desc,
                                      "motiontrack/Command", nullptr, nullptr),
                     "create topic Command");
  t.replies = check(dds_create_topic(participant, &motiontrack_wire_CommandReply_desc,
                                     "motiontrack/CommandReply", nullptr, nullptr),
                    "create topic CommandReply");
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
}

// Status: every reader, late joiners too, gets each stream's current status.
inline void status_qos(dds_qos_t* q, const QosParams& p) {
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, seconds(1));
  dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, seconds(p.liveliness_s));
}

// Commands and replies: reliable, none lost, none kept for late joiners.
inline void command_qos(dds_qos_t* q) {
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, seconds(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 64);
}

} // namespace motiontrack::net
