# motiontrack_track: the paper's tracker: the Kalman filter in reference
# coordinates, the one tracking loop of a stream's targets, and the table of
# its parameters; targets started, confirmed and ended by an object
# detector's boxes; and a detector-only multi-object tracker (ByteTrack's
# association), the peer of the MOT figures.
add_library(motiontrack_track
  auto_targets.cpp
  byte_tracker.cpp
  kalman_filter.cpp
  stream_tracker.cpp
  tracker_options.cpp)
target_link_libraries(motiontrack_track PUBLIC motiontrack_common motiontrack_motion motiontrack_detect)
