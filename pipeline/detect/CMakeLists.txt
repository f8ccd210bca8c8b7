# motiontrack_detect: the detectors behind one interface (NanoTrack on
# XNNPACK or OpenCV DNN, NCC), their crops and score windows, the model
# files, and onnx/: ONNX read and converted to XNNPACK without the ONNX
# library.
add_library(motiontrack_detect
  crop.cpp
  detector.cpp
  model_files.cpp
  nanotrack_detector.cpp
  nanotrack_nets.cpp
  ncc_detector.cpp
  object_detector.cpp
  score_window.cpp
  onnx/clip_rewrite.cpp
  onnx/host_ops.cpp
  onnx/int8.cpp
  onnx/onnx_graph.cpp
  onnx/protobuf_wire.cpp
  onnx/xnnpack_program.cpp)
target_link_libraries(motiontrack_detect PUBLIC motiontrack_common PRIVATE motiontrack_xnnpack)
motiontrack_avx2_kernels(motiontrack_detect onnx/matmul_avx2.cpp)
