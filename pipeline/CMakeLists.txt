# The tracking core, one library a folder; each links only the folders below
# it (tests/check_layers.cmake refuses an include that goes up):
#   common ← scene, motion, detect, mask ← track ← live/sources, live ← eval
# None knows DDS or HTTP. motiontrack_pipeline is the core for a caller
# that wants all of it (the tracker, its detectors, masks, the scene).

# Our AVX2 kernels (the grey halving, FAST, ORB's descriptors, the heads'
# MatMul): files of their own, built for AVX2 and called only after a
# runtime check (common/cpu_features.h), so the libraries still run on any
# x86-64.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(MOTIONTRACK_AVX2_KERNELS ON)
else()
  set(MOTIONTRACK_AVX2_KERNELS OFF)
endif()
function(motiontrack_avx2_kernels target)
  if(MOTIONTRACK_AVX2_KERNELS)
    target_sources(${target} PRIVATE ${ARGN})
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS -mavx2)
    target_compile_definitions(${target} PRIVATE MOTIONTRACK_AVX2_KERNELS=1)
  endif()
endfunction()

add_subdirectory(common)
add_subdirectory(scene)
add_subdirectory(motion)
add_subdirectory(detect)
add_subdirectory(mask)
add_subdirectory(track)
add_subdirectory(live)
add_subdirectory(eval)

add_library(motiontrack_pipeline INTERFACE)
target_link_libraries(motiontrack_pipeline INTERFACE
  motiontrack_common motiontrack_scene motiontrack_motion motiontrack_detect motiontrack_mask
  motiontrack_track)
