# motiontrack_mask: a target's mask inside its box.
add_library(motiontrack_mask mask_segmenter.cpp)
target_link_libraries(motiontrack_mask PUBLIC motiontrack_common)
