# motiontrack_scene: the built-in synthetic scene (frames and exact truth).
add_library(motiontrack_scene synthetic_scene.cpp)
target_link_libraries(motiontrack_scene PUBLIC motiontrack_common)
