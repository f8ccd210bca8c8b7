# The evaluation and benchmark tools: each a command line over the
# libraries it measures, none part of the server.
add_executable(motiontrack-eval motiontrack_eval.cpp)
target_link_libraries(motiontrack-eval PRIVATE motiontrack_eval CLI11::CLI11 spdlog::spdlog)

add_executable(motiontrack-bench motiontrack_bench.cpp)
target_link_libraries(motiontrack-bench PRIVATE motiontrack_live motiontrack_eval CLI11::CLI11
  spdlog::spdlog nlohmann_json::nlohmann_json PkgConfig::FFMPEG)
# --rtsp runs scripts/rtsp_server.py from the source tree.
target_compile_definitions(motiontrack-bench PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

find_package(benchmark REQUIRED)
add_executable(motiontrack-microbench motiontrack_microbench.cpp)
target_link_libraries(motiontrack-microbench PRIVATE motiontrack_pipeline motiontrack_eval
  benchmark::benchmark)
target_compile_definitions(motiontrack-microbench PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(motiontrack-dds-bench motiontrack_dds_bench.cpp)
target_link_libraries(motiontrack-dds-bench PRIVATE motiontrack_net CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(motiontrack-mask-eval motiontrack_mask_eval.cpp)
target_link_libraries(motiontrack-mask-eval PRIVATE motiontrack_live motiontrack_eval CLI11::CLI11
  spdlog::spdlog nlohmann_json::nlohmann_json)

# The viewer load of the web benchmark (scripts/benchmark-web.sh).
add_executable(motiontrack-web-load load_viewers.cpp)
target_link_libraries(motiontrack-web-load PRIVATE motiontrack_web motiontrack_civetweb CLI11::CLI11)

# The object detector against multi-target ground truth.
add_executable(motiontrack-detect-eval motiontrack_detect_eval.cpp)
target_link_libraries(motiontrack-detect-eval PRIVATE motiontrack_eval CLI11::CLI11 spdlog::spdlog
  nlohmann_json::nlohmann_json)
