# The server's own parts (config, the DDS bridge, metrics, runtime streams,
# the standby), a library so that tests use them, and its executable.
add_library(motiontrack_server_core
  config.cpp
  dds_bridge.cpp
  preview_sink.cpp
  log_sink.cpp
  metrics_server.cpp
  metrics_text.cpp
  runtime_streams.cpp
  server.cpp
  standby.cpp)
target_link_libraries(motiontrack_server_core
  PUBLIC motiontrack_live motiontrack_net yaml-cpp motiontrack_civetweb spdlog::spdlog)

add_executable(motiontrack-server motiontrack_server.cpp)
target_link_libraries(motiontrack-server PRIVATE motiontrack_server_core CLI11::CLI11 spdlog::spdlog)
