cmake_minimum_required(VERSION 3.22)
project(MotionTrack VERSION 0.1.0 LANGUAGES C CXX)

# --- Options (all prefixed MOTIONTRACK_, documented in docs/configuration.md) ------------
option(MOTIONTRACK_BUILD_TESTS "Build the GoogleTest suite (ctest)" ON)
option(MOTIONTRACK_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MOTIONTRACK_TSAN "Build with ThreadSanitizer (exclusive with MOTIONTRACK_SANITIZE)" OFF)
option(MOTIONTRACK_WERROR "Treat compiler warnings as errors" OFF)
option(MOTIONTRACK_FUZZ "Build the libFuzzer targets (tests/fuzz; clang; implies MOTIONTRACK_SANITIZE)" OFF)
if(MOTIONTRACK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MOTIONTRACK_FUZZ needs clang: -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  set(MOTIONTRACK_SANITIZE ON)
endif()

if(MOTIONTRACK_SANITIZE AND MOTIONTRACK_TSAN)
  message(FATAL_ERROR "MOTIONTRACK_SANITIZE and MOTIONTRACK_TSAN cannot be combined")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(OpenCV 4.5 REQUIRED COMPONENTS core imgproc imgcodecs videoio video features2d calib3d dnn tracking ximgproc)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CycloneDDS REQUIRED)
# Debian's civetweb CMake package also names the civetweb executable (from
# another package), so the library is found directly.
find_path(CIVETWEB_INCLUDE_DIR civetweb.h REQUIRED)
find_library(CIVETWEB_LIBRARY civetweb REQUIRED)
add_library(motiontrack_civetweb INTERFACE)
target_include_directories(motiontrack_civetweb INTERFACE ${CIVETWEB_INCLUDE_DIR})
target_link_libraries(motiontrack_civetweb INTERFACE ${CIVETWEB_LIBRARY})
# XNNPACK (libxnnpack-dev) ships no CMake or pkg-config file; its header
# includes pthreadpool.h (libpthreadpool-dev), which it does not depend on.
find_path(XNNPACK_INCLUDE_DIR xnnpack.h REQUIRED)
find_path(PTHREADPOOL_INCLUDE_DIR pthreadpool.h REQUIRED)
find_library(XNNPACK_LIBRARY XNNPACK REQUIRED)
add_library(motiontrack_xnnpack INTERFACE)
target_include_directories(motiontrack_xnnpack INTERFACE ${XNNPACK_INCLUDE_DIR} ${PTHREADPOOL_INCLUDE_DIR})
target_link_libraries(motiontrack_xnnpack INTERFACE ${XNNPACK_LIBRARY})

# FFmpeg's libraries (libavformat-dev & co.), for files and RTSP: through
# pkg-config, as Debian ships them.
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libswscale libavutil)

# Common compile settings, applied per target (never as global flags).
add_library(motiontrack_settings INTERFACE)
target_compile_features(motiontrack_settings INTERFACE cxx_std_20)
target_compile_options(motiontrack_settings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${MOTIONTRACK_WERROR}>:-Werror>)
target_include_directories(motiontrack_settings INTERFACE ${PROJECT_SOURCE_DIR})
if(MOTIONTRACK_SANITIZE)
  target_compile_options(motiontrack_settings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(motiontrack_settings INTERFACE -fsanitize=address,undefined)
  # Tests that measure memory ask LeakSanitizer instead (ASan's quarantine
  # holds freed memory on purpose, so resident size says nothing there).
  target_compile_definitions(motiontrack_settings INTERFACE MOTIONTRACK_ASAN=1)
endif()
if(MOTIONTRACK_FUZZ)
  # Coverage for libFuzzer in every library; only the targets link its main.
  target_compile_options(motiontrack_settings INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(MOTIONTRACK_TSAN)
  target_compile_options(motiontrack_settings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(motiontrack_settings INTERFACE -fsanitize=thread)
  target_compile_definitions(motiontrack_settings INTERFACE MOTIONTRACK_TSAN=1)
endif()

add_subdirectory(pipeline)
add_subdirectory(net)
add_subdirectory(web)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(tools)

if(MOTIONTRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MOTIONTRACK_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
