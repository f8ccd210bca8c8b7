# motiontrack-client: the command-line DDS client (streams, watch, record,
# replay, targets), over net/ only, and its output formats (JSON lines, MOT
# lines, recordings) as a library so that tests and fuzzers use them.
add_library(motiontrack_track_formats track_formats.cpp)
target_link_libraries(motiontrack_track_formats
  PUBLIC motiontrack_net motiontrack_eval nlohmann_json::nlohmann_json)

add_executable(motiontrack-client motiontrack_client.cpp)
target_link_libraries(motiontrack-client PRIVATE motiontrack_track_formats CLI11::CLI11
  ${OpenCV_LIBS})
