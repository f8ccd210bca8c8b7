// libFuzzer target: what the gateway reads from browsers (web/requests.h).
// The first byte picks the parser: a path (decoded and split), an
// add-target body (and the same bytes as an add-stream body), a WebSocket
// subscription. Checks: an accepted body is a
// finite box and a label within its bound; an accepted subscription holds
// at most the bound of ids, each within its own; a path's segments never
// hold a '/', and decoding never makes a path longer.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "net/limits.h"
#include "web/requests.h"

namespace mt = motiontrack;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0)
    return 0;
  const std::string_view in(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
  case 0: {
    const std::string path = mt::web::percent_decode(in);
    if (path.size() > in.size())
      std::abort(); // decoding never grows
    for (const std::string& s : mt::web::split_path(path))
      if (s.find('/') != std::string::npos)
        std::abort();
    break;
  }
  case 1: {
    const auto r = mt::web::parse_add_target(in, "s");
    // A refusal goes back to the client in JSON: it quotes nothing raw.
    if (const auto* why = std::get_if<std::string>(&r))
      if (!mt::net::text_problem(*why, 4096).empty())
        std::abort();
    if (const auto* c = std::get_if<mt::net::CommandData>(&r)) {
      for (const float v : {c->box.x, c->box.y, c->box.w, c->box.h})
        if (!std::isfinite(v))
          std::abort();
      if (!mt::net::text_problem(c->label, mt::net::kMaxLabelLength).empty())
        std::abort();
    }
    // The same bytes as an add-stream body: an accepted one names a server
    // and carries an entry, each within its bound.
    const auto a = mt::web::parse_add_stream(in);
    if (const auto* c = std::get_if<mt::net::CommandData>(&a))
      if (c->server.empty() ||
          !mt::net::text_problem(c->server, mt::net::kMaxServerNameLength).empty() ||
          c->spec.empty() || !mt::net::spec_problem(c->spec).empty())
        std::abort();
    break;
  }
  default:
    if (const auto s = mt::web::parse_subscription(in)) {
      if (s->streams.size() > mt::net::kMaxViewerStreams)
        std::abort();
      for (const auto& id : s->streams)
        if (!mt::net::text_problem(id, mt::net::kMaxStreamIdLength).empty())
          std::abort();
    }
  }
  return 0;
}
