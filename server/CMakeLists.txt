# Executables: wiring and command lines over the libraries.
add_executable(motiontrack-eval motiontrack_eval.cpp)
target_link_libraries(motiontrack-eval PRIVATE motiontrack_eval CLI11::CLI11 spdlog::spdlog)

# The server's own parts (config, metrics), a library so that tests use them.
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

add_executable(motiontrack-bench motiontrack_bench.cpp)
target_link_libraries(motiontrack-bench PRIVATE motiontrack_live motiontrack_eval CLI11::CLI11
  spdlog::spdlog nlohmann_json::nlohmann_json)

# The client's output formats (JSON lines, MOT lines, recordings).
add_library(motiontrack_track_formats track_formats.cpp)
target_link_libraries(motiontrack_track_formats
  PUBLIC motiontrack_net motiontrack_eval nlohmann_json::nlohmann_json)

find_package(benchmark REQUIRED)
add_executable(motiontrack-microbench motiontrack_microbench.cpp)
target_link_libraries(motiontrack-microbench PRIVATE motiontrack_pipeline motiontrack_eval
  benchmark::benchmark)
target_compile_definitions(motiontrack-microbench PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(motiontrack-client motiontrack_client.cpp)
target_link_libraries(motiontrack-client PRIVATE motiontrack_track_formats CLI11::CLI11
  ${OpenCV_LIBS})

add_executable(motiontrack-dds-bench motiontrack_dds_bench.cpp)
target_link_libraries(motiontrack-dds-bench PRIVATE motiontrack_net CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(motiontrack-mask-eval motiontrack_mask_eval.cpp)
target_link_libraries(motiontrack-mask-eval PRIVATE motiontrack_live motiontrack_eval CLI11::CLI11
  spdlog::spdlog nlohmann_json::nlohmann_json)
