// libFuzzer target: a Command sample as any participant on the domain can
// send it, from its serialised bytes to the reply. The bytes go through
// what Cyclone DDS runs on every sample it receives (the topic type's
// from_ser, which checks and normalises the CDR, then to_sample), then
// through the server's own path: wire::from_wire and handle_command on a
// real LivePipeline (one short synthetic stream, run to its end first, so
// that every command is answered at once instead of waiting for a frame).
// Asserts that every command gets an answer and that a refusal says why.
//
// With MOTIONTRACK_FUZZ_WRITE_SEEDS=DIR it first writes the seed samples it
// serialises itself (tests/fuzz/corpus/fuzz_dds_command/ was made so).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <dds/ddsi/ddsi_sertype.h>

#include "net/participant.h"
#include "net/topics.h"
#include "net/wire_convert.h"
#include "pipeline/live/live_pipeline.h"
#include "server/dds_bridge.h"

namespace mt = motiontrack;
namespace net = motiontrack::net;

namespace {

struct World {
  std::unique_ptr<net::Participant> participant;
  dds_entity_t writer = 0, reader = 0;
  const ddsi_sertype* type = nullptr; // the Command topic's, as Cyclone built it
  std::unique_ptr<mt::LivePipeline> pipeline;
};
World* world = nullptr;

void die(const char* what) {
  fprintf(stderr, "fuzz_dds_command: %s\n", what);
  std::abort();
}

// The serialised form of one command, as a writer on the domain sends it.
std::vector<uint8_t> serialise(World& w, const net::CommandData& c) {
  const motiontrack_wire_Command s = net::wire::to_wire(c);
  ddsi_serdata* sd = ddsi_serdata_from_sample(w.type, SDK_DATA, &s);
  if (!sd)
    die("a seed did not serialise");
  std::vector<uint8_t> bytes(ddsi_serdata_size(sd));
  ddsi_serdata_to_ser(sd, 0, bytes.size(), bytes.data());
  ddsi_serdata_unref(sd);
  return bytes;
}

void write_seeds(World& w, const std::string& dir) {
  std::filesystem::create_directories(dir);
  const auto seed = [&](const std::string& name, net::CommandData c) {
    c.client_id = "fuzz-client";
    c.request_id = 7;
    const auto bytes = serialise(w, c);
    std::ofstream(dir + "/" + name, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  };
  net::CommandData add;
  add.kind = net::CommandKind::AddTarget;
  add.stream_id = "s";
  add.box = {100, 80, 40, 40};
  add.label = "person";
  seed("add", add);
  net::CommandData outside = add;
  outside.box = {900, 900, 40, 40};
  seed("add-outside", outside);
  net::CommandData nan = add;
  nan.box.x = std::numeric_limits<float>::quiet_NaN();
  seed("add-nan", nan);
  net::CommandData long_id = add;
  long_id.stream_id = std::string(70000, 'x'); // a 70 KB id
  seed("add-64k-id", long_id);
  net::CommandData escape = add;
  escape.label = "ok\x1b[2J\nforged line"; // a forged log line
  seed("add-escape-label", escape);
  net::CommandData remove;
  remove.kind = net::CommandKind::RemoveTarget;
  remove.stream_id = "s";
  remove.track_id = 1;
  seed("remove", remove);
  net::CommandData list;
  list.kind = net::CommandKind::ListTargets;
  list.stream_id = "s";
  seed("list", list);
  net::CommandData unknown = list;
  unknown.stream_id = "nope";
  seed("list-unknown", unknown);
  // Cameras at runtime: this world's handler has no state file, so both
  // are refused (what is fuzzed is the way there).
  net::CommandData add_stream;
  add_stream.kind = net::CommandKind::AddStream;
  add_stream.server = "";
  add_stream.spec = "id: cam5\nuri: synthetic\nrealtime: true\n";
  seed("add-stream", add_stream);
  net::CommandData add_auto_stream = add_stream;
  add_auto_stream.spec = "id: cam6\nuri: synthetic\nauto_targets:\n  classes: [person, car]\n"
                         "  every_frames: 5\n  zones: [[[0, 200], [640, 200], [640, 480]]]\n";
  seed("add-stream-auto-targets", add_auto_stream);
  net::CommandData remove_stream;
  remove_stream.kind = net::CommandKind::RemoveStream;
  remove_stream.stream_id = "s";
  seed("remove-stream", remove_stream);
}

World* make_world() {
  auto* w = new World;
  // Loopback only (the participant's default), on a domain no test uses.
  w->participant = std::make_unique<net::Participant>(std::string(), 231);
  const net::Topics t = net::create_topics(w->participant->handle());
  w->writer = net::check(dds_create_writer(w->participant->handle(), t.commands, nullptr, nullptr),
                         "create Command writer");
  w->reader = net::check(dds_create_reader(w->participant->handle(), t.commands, nullptr, nullptr),
                         "create Command reader");
  // The topic's sertype, taken from a sample of it (0.10 has no call that
  // returns a topic's sertype): the one Cyclone decodes received data with.
  motiontrack_wire_Command probe{};
  char probe_id[] = "probe", empty[] = "";
  probe.client_id = probe_id;
  probe.stream_id = probe.label = probe.server = probe.spec = empty;
  net::check(dds_write(w->writer, &probe), "write the probe");
  ddsi_serdata* sd = nullptr;
  dds_sample_info_t info;
  for (int i = 0; i < 500 && dds_takecdr(w->reader, &sd, 1, &info, DDS_ANY_STATE) != 1; ++i)
    dds_sleepfor(DDS_MSECS(10));
  if (!sd)
    die("the probe sample never arrived");
  w->type = ddsi_sertype_ref(sd->type);
  ddsi_serdata_unref(sd);

  mt::StreamParams s;
  s.id = "s";
  s.source.uri = "synthetic";
  s.source.synthetic.frames = 3;
  s.source.synthetic.targets = 1;
  mt::LivePipelineParams lp;
  lp.workers = 1;
  lp.max_targets_per_stream = 4;
  mt::DetectorParams d;
  d.kind = mt::DetectorKind::Ncc;
  w->pipeline = std::make_unique<mt::LivePipeline>(lp, mt::TrackerParams::variant("full"), d,
                                                   std::vector<mt::StreamParams>{s});
  w->pipeline->start();
  if (!w->pipeline->wait_until_done(30))
    die("the synthetic stream did not end");
  if (const char* dir = std::getenv("MOTIONTRACK_FUZZ_WRITE_SEEDS"))
    write_seeds(*w, dir);
  return w;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (!world)
    world = make_world();
  World& w = *world;
  // What a reader does with a DATA submessage's payload: from_ser refuses
  // bytes that are not a valid Command (nullptr), which DDS drops.
  ddsrt_iovec_t iov;
  iov.iov_base = const_cast<uint8_t*>(data);
  iov.iov_len = ddsrt_iov_len_t(size);
  ddsi_serdata* sd = ddsi_serdata_from_ser_iov(w.type, SDK_DATA, 1, &iov, size);
  if (!sd)
    return 0;
  motiontrack_wire_Command sample{};
  const bool decoded = ddsi_serdata_to_sample(sd, &sample, nullptr, nullptr);
  ddsi_serdata_unref(sd);
  if (!decoded) {
    ddsi_sertype_free_sample(w.type, &sample, DDS_FREE_CONTENTS);
    return 0;
  }
  const net::CommandData command = net::wire::from_wire(sample);
  ddsi_sertype_free_sample(w.type, &sample, DDS_FREE_CONTENTS);

  const net::ReplyData reply = net::wait_for_reply(mt::handle_command(*w.pipeline, command));
  if (!reply.ok && reply.error.empty())
    die("a refusal without a reason");
  // The stream has ended: nothing may be added or removed any more.
  if (reply.ok && command.kind != net::CommandKind::ListTargets)
    die("a command changed an ended stream");
  if (reply.error.size() > 4096)
    die("a reply's error grew with the input");
  return 0;
}
