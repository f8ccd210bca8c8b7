# motiontrack_motion: camera motion, the homography between a stream's
# reference frame and the current one (corners, flow, ORB, the robust fit),
# and the slice schedule of a stream.
add_library(motiontrack_motion
  binary_match.cpp
  camera_motion.cpp
  fast_corners.cpp
  grey_halve.cpp
  homography_fit.cpp
  orb_features.cpp
  shi_tomasi.cpp
  stream_motion.cpp)
target_link_libraries(motiontrack_motion PUBLIC motiontrack_common)
# The corners' eigenvalue loop takes a square root per pixel: without errno
# (never read), the compiler can vectorise it.
set_source_files_properties(shi_tomasi.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
motiontrack_avx2_kernels(motiontrack_motion grey_halve_avx2.cpp fast_corners_avx2.cpp
  orb_descriptor_avx2.cpp)
