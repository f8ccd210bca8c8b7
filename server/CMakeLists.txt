# Executables: wiring and command lines over the libraries.
add_executable(motiontrack-eval motiontrack_eval.cpp)
target_link_libraries(motiontrack-eval PRIVATE motiontrack_eval CLI11::CLI11 spdlog::spdlog)
