find_package(GTest REQUIRED)
include(GoogleTest)

# One test_<unit>.cpp per unit. Every test runs on a fresh clone: the
# models are in models/, and footage is the synthetic scene written at test
# time (tests/synthetic_footage.h). Where a real clip of ../shared (or
# MOTIONTRACK_DATA) is present, the same tests also run on it, as test
# cases of their own (".../vot_book"); without it they are not listed.
set(MOTIONTRACK_TESTS
  test_auto_targets
  test_byte_tracker
  test_camera_motion
  test_channel_mean
  test_detector
  test_geometry
  test_kalman_filter
  test_mot_metrics
  test_protocol
  test_search_region
  test_sequence
  test_stream_tracker)

foreach(name IN LISTS MOTIONTRACK_TESTS)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE motiontrack_eval GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endforeach()

# The tracker's parameter table against the shipped config and the docs.
add_executable(test_tracker_options test_tracker_options.cpp)
target_link_libraries(test_tracker_options PRIVATE motiontrack_track GTest::gtest GTest::gtest_main)
target_compile_definitions(test_tracker_options PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_tracker_options DISCOVERY_TIMEOUT 60)

# The one tracking loop: the live and the offline path on real sequences.
add_executable(test_replay test_replay.cpp)
target_link_libraries(test_replay PRIVATE motiontrack_eval GTest::gtest GTest::gtest_main)
gtest_discover_tests(test_replay DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "pipeline;data" TIMEOUT 600)

# End to end through the real binary.
add_executable(test_eval_cli test_eval_cli.cpp)
target_link_libraries(test_eval_cli PRIVATE motiontrack_eval nlohmann_json::nlohmann_json
  GTest::gtest GTest::gtest_main)
target_compile_definitions(test_eval_cli PRIVATE MOTIONTRACK_EVAL_BIN="$<TARGET_FILE:motiontrack-eval>")
add_dependencies(test_eval_cli motiontrack-eval)
gtest_discover_tests(test_eval_cli DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "cli")

# The live pipeline and the server's parts. test_spsc_ring and
# test_live_pipeline and test_live_auto_targets are also built with ThreadSanitizer by
# scripts/test.sh.
foreach(name test_spsc_ring test_live_pipeline test_live_auto_targets)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE motiontrack_live GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "pipeline")
endforeach()
# Files read by FFmpeg's libraries against OpenCV's reader.
add_executable(test_ffmpeg_video test_ffmpeg_video.cpp own_network.cpp)
# (FFmpeg itself too: one test writes a clip with a display matrix.)
target_link_libraries(test_ffmpeg_video PRIVATE motiontrack_live PkgConfig::FFMPEG GTest::gtest
  GTest::gtest_main)
gtest_discover_tests(test_ffmpeg_video DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "pipeline")
# The shipped models: checksums, the Clip rewrite, loading.
find_package(OpenSSL REQUIRED)
add_executable(test_models test_models.cpp)
target_link_libraries(test_models PRIVATE motiontrack_pipeline OpenSSL::Crypto GTest::gtest GTest::gtest_main)
target_compile_definitions(test_models PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_models DISCOVERY_TIMEOUT 60)
# The XNNPACK converter against OpenCV DNN.
add_executable(test_xnnpack test_xnnpack.cpp)
target_link_libraries(test_xnnpack PRIVATE motiontrack_eval GTest::gtest GTest::gtest_main)
target_compile_definitions(test_xnnpack PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_xnnpack DISCOVERY_TIMEOUT 60)

add_executable(test_xnnpack_int8 test_xnnpack_int8.cpp)
target_link_libraries(test_xnnpack_int8 PRIVATE motiontrack_detect GTest::gtest GTest::gtest_main)
target_compile_definitions(test_xnnpack_int8 PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_xnnpack_int8 DISCOVERY_TIMEOUT 60)
# YOLOX-nano: decoding, the XNNPACK backend against OpenCV DNN, real people.
add_executable(test_object_detector test_object_detector.cpp)
target_link_libraries(test_object_detector PRIVATE motiontrack_eval GTest::gtest GTest::gtest_main)
target_compile_definitions(test_object_detector PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_object_detector DISCOVERY_TIMEOUT 60)

add_executable(test_config test_config.cpp)
target_link_libraries(test_config PRIVATE motiontrack_server_core GTest::gtest GTest::gtest_main)
target_compile_definitions(test_config PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_config DISCOVERY_TIMEOUT 60)

add_executable(test_runtime_streams test_runtime_streams.cpp)
target_link_libraries(test_runtime_streams PRIVATE motiontrack_server_core GTest::gtest
  GTest::gtest_main)
gtest_discover_tests(test_runtime_streams DISCOVERY_TIMEOUT 60)

# RTSP through a real GStreamer RTSP server on 127.0.0.1 (scripts/rtsp_server.py).
add_executable(test_rtsp_source test_rtsp_source.cpp own_network.cpp)
target_link_libraries(test_rtsp_source PRIVATE motiontrack_live motiontrack_eval GTest::gtest GTest::gtest_main)
target_compile_definitions(test_rtsp_source PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Serial: a live source under a CPU shared with other tests drops frames.
gtest_discover_tests(test_rtsp_source DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS "rtsp" TIMEOUT 120 RUN_SERIAL TRUE)

# motiontrack-server end to end (exit codes, SIGTERM, /metrics).
add_executable(test_server_cli test_server_cli.cpp own_network.cpp)
target_link_libraries(test_server_cli PRIVATE motiontrack_settings motiontrack_common GTest::gtest
  GTest::gtest_main)
target_compile_definitions(test_server_cli PRIVATE
  MOTIONTRACK_SERVER_BIN="$<TARGET_FILE:motiontrack-server>" MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_server_cli motiontrack-server)
gtest_discover_tests(test_server_cli DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "cli")

# DDS on real Cyclone DDS, loopback only. Serial: the tests of one process
# must not see another test process's servers on the same domain.
add_executable(test_dds test_dds.cpp own_network.cpp)
target_link_libraries(test_dds PRIVATE motiontrack_server_core motiontrack_track_formats motiontrack_idl
  CycloneDDS::ddsc GTest::gtest GTest::gtest_main)
target_compile_definitions(test_dds PRIVATE MOTIONTRACK_SERVER_BIN="$<TARGET_FILE:motiontrack-server>"
  MOTIONTRACK_CLIENT_BIN="$<TARGET_FILE:motiontrack-client>")
add_dependencies(test_dds motiontrack-server motiontrack-client)
gtest_discover_tests(test_dds DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "dds" RUN_SERIAL TRUE TIMEOUT 120)

# The IDL through a second vendor's generator (fastddsgen), skipped with the
# reason when it is not installed.
# A reader built on an older IDL (before members were appended to Track and
# FrameTracks) reads the server's frames.
idlc_generate(TARGET motiontrack_idl_before_class FILES wire/motiontrack_before_class.idl
  WARNINGS no-implicit-extensibility)
add_executable(test_wire_compat test_wire_compat.cpp own_network.cpp)
target_link_libraries(test_wire_compat PRIVATE motiontrack_idl_before_class CycloneDDS::ddsc
  GTest::gtest GTest::gtest_main)
target_include_directories(test_wire_compat PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(test_wire_compat PRIVATE
  MOTIONTRACK_SERVER_BIN="$<TARGET_FILE:motiontrack-server>" MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_wire_compat motiontrack-server)
gtest_discover_tests(test_wire_compat DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "dds" RUN_SERIAL TRUE)

add_test(NAME Idl.FastDdsGenAcceptsIt
  COMMAND bash ${PROJECT_SOURCE_DIR}/tests/tools/idl_second_generator.sh
    ${PROJECT_SOURCE_DIR}/net/motiontrack.idl)
set_tests_properties(Idl.FastDdsGenAcceptsIt PROPERTIES SKIP_RETURN_CODE 77 LABELS "dds")

# The statistics that the tracker's tuned values and claims rest on
# (scripts/eval-stats.py, scripts/cross-validate.py), on made-up scores.
add_test(NAME StatsScripts.BootstrapAndCrossValidationRule
  COMMAND python3 ${PROJECT_SOURCE_DIR}/tests/tools/test_stats_scripts.py)
set_tests_properties(StatsScripts.BootstrapAndCrossValidationRule PROPERTIES LABELS "cli")

add_executable(test_mask_segmenter test_mask_segmenter.cpp)
target_link_libraries(test_mask_segmenter PRIVATE motiontrack_server_core GTest::gtest GTest::gtest_main)
gtest_discover_tests(test_mask_segmenter DISCOVERY_TIMEOUT 60)

# What the gateway reads from browsers, as pure functions (no socket).
add_executable(test_web_requests test_web_requests.cpp)
target_link_libraries(test_web_requests PRIVATE motiontrack_web GTest::gtest GTest::gtest_main)
gtest_discover_tests(test_web_requests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "web")

# The web gateway: static rules, config, HTTP over 127.0.0.1, and end to end
# with an in-process server on real DDS (a domain of the test's own).
add_executable(test_web_gateway test_web_gateway.cpp own_network.cpp)
target_link_libraries(test_web_gateway PRIVATE motiontrack_web motiontrack_server_core
  motiontrack_civetweb GTest::gtest GTest::gtest_main)
target_compile_definitions(test_web_gateway PRIVATE MOTIONTRACK_SERVER_BIN="$<TARGET_FILE:motiontrack-server>"
  MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_web_gateway motiontrack-server)
gtest_discover_tests(test_web_gateway DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "web;dds" TIMEOUT 120)

# The page in a real browser: Debian's chromium through playwright-core
# (web/package.json; scripts/install-deps.sh installs both). The test
# starts its own server and gateway on 127.0.0.1 and a DDS domain of its
# own, and skips with the reason when chromium or playwright-core is absent.
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME web_browser
    COMMAND ${PROJECT_SOURCE_DIR}/tests/tools/own-network.sh ${NODE_EXECUTABLE} --test --test-reporter=spec ${PROJECT_SOURCE_DIR}/web/tests/browser.test.mjs)
  set_tests_properties(web_browser PROPERTIES
    ENVIRONMENT "MOTIONTRACK_BUILD=${CMAKE_BINARY_DIR};MOTIONTRACK_ARTIFACTS=${CMAKE_BINARY_DIR}/test-artifacts"
    LABELS "web;browser;dds" TIMEOUT 300 SKIP_REGULAR_EXPRESSION "skipped [1-9]")
  # The same checks against a gateway in a lab of hosts: servers
  # on two hosts, the gateway, chromium and the checking client on a third.
  # Root only (skipped with the reason otherwise); serial as the lab tests.
  add_test(NAME web_browser_lab
    COMMAND ${NODE_EXECUTABLE} --test --test-reporter=spec ${PROJECT_SOURCE_DIR}/web/tests/browser-lab.test.mjs)
  set_tests_properties(web_browser_lab PROPERTIES
    ENVIRONMENT "MOTIONTRACK_BUILD=${CMAKE_BINARY_DIR};MOTIONTRACK_ARTIFACTS=${CMAKE_BINARY_DIR}/test-artifacts"
    LABELS "web;browser;lab" TIMEOUT 240 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "skipped [1-9]")
else()
  message(STATUS "node not found: the browser test (web_browser) is not registered")
endif()

# Across hosts: servers, clients and the gateway in a lab of
# network namespaces (scripts/netlab.sh, tests/net_lab.h) on the network
# profile. Needs root; skipped with the reason otherwise. Serial: each test
# builds and removes its own lab.
add_executable(test_lab test_lab.cpp)
target_link_libraries(test_lab PRIVATE motiontrack_net GTest::gtest GTest::gtest_main)
target_compile_definitions(test_lab PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MOTIONTRACK_SERVER_BIN="$<TARGET_FILE:motiontrack-server>"
  MOTIONTRACK_CLIENT_BIN="$<TARGET_FILE:motiontrack-client>"
  MOTIONTRACK_WEB_BIN="$<TARGET_FILE:motiontrack-web>")
add_dependencies(test_lab motiontrack-server motiontrack-client motiontrack-web)
gtest_discover_tests(test_lab DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "lab;dds" RUN_SERIAL TRUE TIMEOUT 180)

# DDS Security: the certificates and signed documents of
# scripts/make-dds-security.sh, a real server and clients with Cyclone's
# security plugins, loopback and a domain of its own.
add_executable(test_security test_security.cpp own_network.cpp)
target_link_libraries(test_security PRIVATE motiontrack_settings GTest::gtest GTest::gtest_main)
target_compile_definitions(test_security PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MOTIONTRACK_SERVER_BIN="$<TARGET_FILE:motiontrack-server>"
  MOTIONTRACK_CLIENT_BIN="$<TARGET_FILE:motiontrack-client>")
add_dependencies(test_security motiontrack-server motiontrack-client)
gtest_discover_tests(test_security DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "dds;security" RUN_SERIAL TRUE TIMEOUT 180)

# The layers: no folder includes one above it (tests/check_layers.cmake).
add_test(NAME layers
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake)
set_tests_properties(layers PROPERTIES LABELS "unit")
