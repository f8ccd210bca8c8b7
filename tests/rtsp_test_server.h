// The RTSP tests' camera: scripts/rtsp_server.py streaming a folder of
// images on 127.0.0.1 (tools/rtsp_server_process.h runs it).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "tools/rtsp_server_process.h"

namespace motiontrack::test {

using tools::free_port;

class RtspTestServer {
public:
  RtspTestServer(std::string images, int port) : images_(std::move(images)), port_(port) {}

  std::string url() const { return "rtsp://127.0.0.1:" + std::to_string(port_) + "/stream"; }

  // Returns an empty string once the server listens, else what went wrong.
  std::string start(int first_image = 1, bool loop = false) {
    std::vector<std::string> source = {"--images", images_, "--start", std::to_string(first_image)};
    if (loop)
      source.push_back("--loop");
    process_ = std::make_unique<tools::RtspServerProcess>(
        std::string(MOTIONTRACK_SOURCE_DIR) + "/scripts/rtsp_server.py", source, port_);
    return process_->start();
  }

  void kill() {
    if (process_)
      process_->kill();
  }

private:
  std::string images_;
  int port_;
  std::unique_ptr<tools::RtspServerProcess> process_;
};

} // namespace motiontrack::test
