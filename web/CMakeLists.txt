# motiontrack_web: the browser gateway (a DDS client through motiontrack_net,
# HTTP and WebSocket through civetweb) and its executable. Depends on net/
# and on pipeline/common for the strict YAML reader only.
add_library(motiontrack_web
  connection_limit.cpp
  gateway.cpp
  gateway_config.cpp
  http_server.cpp
  requests.cpp
  json_codec.cpp
  static_files.cpp
  viewer.cpp)
target_link_libraries(motiontrack_web
  PUBLIC motiontrack_net motiontrack_common nlohmann_json::nlohmann_json
  PRIVATE motiontrack_civetweb yaml-cpp Threads::Threads)
target_compile_definitions(motiontrack_web PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(motiontrack-web main.cpp)
target_link_libraries(motiontrack-web PRIVATE motiontrack_web CLI11::CLI11 spdlog::spdlog)
