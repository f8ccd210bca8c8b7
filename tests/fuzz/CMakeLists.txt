# libFuzzer targets (MOTIONTRACK_FUZZ=ON, clang only): one per parser that
# takes input from outside. scripts/fuzz.sh builds and runs them with
# AddressSanitizer and UndefinedBehaviorSanitizer on tests/fuzz/corpus/.
set(MOTIONTRACK_FUZZ_TARGETS
  fuzz_server_config:motiontrack_server_core
  fuzz_mask_rle:motiontrack_server_core
  fuzz_gateway_config:motiontrack_web
  fuzz_web_requests:motiontrack_web
  fuzz_onnx_rewrite:motiontrack_pipeline
  fuzz_onnx_program:motiontrack_pipeline
  fuzz_recording_line:motiontrack_track_formats
  fuzz_mot_file:motiontrack_eval
  fuzz_class_names:motiontrack_detect
  fuzz_video_file:motiontrack_live
  fuzz_image_header:motiontrack_live
  fuzz_text_limits:motiontrack_settings
  fuzz_dds_command:motiontrack_server_core)
foreach(entry IN LISTS MOTIONTRACK_FUZZ_TARGETS)
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 lib)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${lib} motiontrack_settings)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
# The command target decodes CDR as Cyclone does: it needs the topic types.
target_link_libraries(fuzz_dds_command PRIVATE motiontrack_idl CycloneDDS::ddsc)
