# motiontrack_eval: sequences, the VOT protocol, metrics and plots, and the
# replay of a sequence through the live pipeline.
add_library(motiontrack_eval
  eval_tracker.cpp
  mot_metrics.cpp
  plot.cpp
  protocol.cpp
  replay.cpp
  sequence.cpp)
target_link_libraries(motiontrack_eval
  PUBLIC motiontrack_track motiontrack_live motiontrack_scene nlohmann_json::nlohmann_json)
