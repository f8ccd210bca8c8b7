// Bounds on what reaches MotionTrack from outside (config, DDS commands,
// the web gateway's WebSocket), in one place, each with its reason. Every
// entry point checks against these and refuses, naming the bound.
#pragma once

#include <cstddef>

namespace motiontrack::net {

// A stream id keys every sample and names a DDS topic of its own
// (motiontrack/Preview/<escaped id>); Cyclone DDS fails or crashes on
// topic names of tens of KiB. 128 characters is far more than any camera
// name needs.
constexpr size_t kMaxStreamIdLength = 128;

// Streams one browser viewer may subscribe to at once: each costs a DDS
// reader in the gateway. A server has 16 streams by default (64 at most
// through pipeline.max_streams would be unusual); 64 leaves room for
// several servers.
constexpr size_t kMaxViewerStreams = 64;

} // namespace motiontrack::net
