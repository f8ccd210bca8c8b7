# motiontrack_sources: where frames come from (V4L2, RTSP and files through
# FFmpeg, image folders, the synthetic scene), each open bounded.
add_library(motiontrack_sources
  sources/ffmpeg_video.cpp
  sources/frame_source.cpp
  sources/image_header.cpp)
target_link_libraries(motiontrack_sources PUBLIC motiontrack_common motiontrack_scene
  PRIVATE PkgConfig::FFMPEG)

# motiontrack_live: the live stage pipeline: a stream's capture thread, the
# rings between stages, one unit a stage (stages/), the wiring and the
# runtime target API (live_pipeline).
add_library(motiontrack_live
  fault_log.cpp
  live_pipeline.cpp
  stream_capture.cpp
  target_places.cpp
  stages/capture_handover.cpp
  stages/detection_worker.cpp
  stages/flow_stage.cpp
  stages/homography_stage.cpp
  stages/prediction_stage.cpp
  stages/publish_stage.cpp
  stages/update_stage.cpp)
target_link_libraries(motiontrack_live PUBLIC motiontrack_track motiontrack_mask motiontrack_sources
  Threads::Threads)
