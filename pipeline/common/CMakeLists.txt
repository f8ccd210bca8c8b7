# motiontrack_common: what every part of the core uses: boxes and homography
# mapping, the least-cost assignment, pooled image buffers, downscaling, a frame's mean colour, the CPU's features, where data
# and models are found, and the strict YAML reader of every configuration.
add_library(motiontrack_common
  assignment.cpp
  buffer_pool.cpp
  channel_mean.cpp
  cpu_features.cpp
  data_paths.cpp
  downscale.cpp
  geometry.cpp
  yaml_section.cpp)
target_link_libraries(motiontrack_common PUBLIC motiontrack_settings ${OpenCV_LIBS} Eigen3::Eigen yaml-cpp)
target_compile_definitions(motiontrack_common PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(MOTIONTRACK_AVX2_KERNELS)
  target_compile_definitions(motiontrack_common PRIVATE MOTIONTRACK_AVX2_KERNELS=1)
endif()
motiontrack_avx2_kernels(motiontrack_common channel_mean_avx2.cpp)
