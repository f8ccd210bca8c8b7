# motiontrack_pipeline: the tracking core (pure math, camera motion,
# detectors, the per-stream tracker). Knows nothing of DDS or HTTP.
add_library(motiontrack_pipeline
  binary_match.cpp
  buffer_pool.cpp
  camera_motion.cpp
  cpu_features.cpp
  crop.cpp
  data_paths.cpp
  detector.cpp
  downscale.cpp
  fast_corners.cpp
  geometry.cpp
  grey_halve.cpp
  homography_fit.cpp
  kalman_filter.cpp
  mask_segmenter.cpp
  model_files.cpp
  nanotrack_detector.cpp
  nanotrack_nets.cpp
  ncc_detector.cpp
  orb_features.cpp
  onnx/clip_rewrite.cpp
  onnx/host_ops.cpp
  onnx/onnx_graph.cpp
  onnx/protobuf_wire.cpp
  onnx/xnnpack_program.cpp
  score_window.cpp
  shi_tomasi.cpp
  stream_motion.cpp
  stream_tracker.cpp
  synthetic_scene.cpp)
target_link_libraries(motiontrack_pipeline
  PUBLIC motiontrack_settings ${OpenCV_LIBS} Eigen3::Eigen
  PRIVATE motiontrack_xnnpack)
target_compile_definitions(motiontrack_pipeline
  PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The corners' eigenvalue loop takes a square root per pixel: without errno
# (never read), the compiler can vectorise it.
set_source_files_properties(shi_tomasi.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
# Our AVX2 kernels (the grey halving, FAST, ORB's descriptors, the heads'
# MatMul): files of
# their own, built for AVX2 and called only after a runtime check
# (cpu_features.h), so the library still runs on any x86-64.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(avx2_kernels grey_halve_avx2.cpp fast_corners_avx2.cpp orb_descriptor_avx2.cpp
                   onnx/matmul_avx2.cpp)
  target_sources(motiontrack_pipeline PRIVATE ${avx2_kernels})
  set_source_files_properties(${avx2_kernels} PROPERTIES COMPILE_OPTIONS -mavx2)
  target_compile_definitions(motiontrack_pipeline PRIVATE MOTIONTRACK_AVX2_KERNELS=1)
endif()

# motiontrack_eval: sequences, the VOT protocol, metrics and plots.
add_library(motiontrack_eval
  eval/eval_tracker.cpp
  eval/plot.cpp
  eval/protocol.cpp
  eval/replay.cpp
  eval/sequence.cpp)
target_link_libraries(motiontrack_eval
  PUBLIC motiontrack_pipeline motiontrack_live nlohmann_json::nlohmann_json)

# motiontrack_live: the live stage pipeline (sources, stages, worker pool).
add_library(motiontrack_live
  live/detection_worker.cpp
  live/fault_log.cpp
  live/ffmpeg_video.cpp
  live/flow_stage.cpp
  live/frame_source.cpp
  live/image_header.cpp
  live/homography_stage.cpp
  live/live_pipeline.cpp
  live/prediction_stage.cpp
  live/publish_stage.cpp
  live/stream_capture.cpp
  live/update_stage.cpp)
target_link_libraries(motiontrack_live PUBLIC motiontrack_pipeline Threads::Threads
  PRIVATE PkgConfig::FFMPEG)
