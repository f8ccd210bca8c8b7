find_package(GTest REQUIRED)
include(GoogleTest)

# One test_<unit>.cpp per unit. Tests that need ../shared (models, real
# sequences) skip with a message when it is absent.
set(MOTIONTRACK_TESTS
  test_camera_motion
  test_kalman_filter)

foreach(name IN LISTS MOTIONTRACK_TESTS)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE motiontrack_eval GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endforeach()
