#include "net/preview.h"

#include <cstdio>

#include <dds/dds.h>

#include "motiontrack.h"
#include "net/dds_check.h"
#include "net/wire_convert.h"

namespace motiontrack::net {

std::string preview_topic_name(const std::string& stream_id) {
  std::string name = "motiontrack/Preview/";
  for (const unsigned char c : stream_id) {
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9')) {
      name += char(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof hex, "_%02X", c);
      name += hex;
    }
  }
  return name;
}

namespace {

dds_entity_t create_preview_topic(dds_entity_t participant, const std::string& stream_id) {
  return check(dds_create_topic(participant, &motiontrack_wire_Preview_desc,
                                preview_topic_name(stream_id).c_str(), nullptr, nullptr),
               "create topic " + preview_topic_name(stream_id));
}

// Best-effort keep-last 1, exclusively owned, on both sides (see the
// header; readers and writers must agree on the ownership kind to match).
void preview_qos(dds_qos_t* q) {
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_ownership(q, DDS_OWNERSHIP_EXCLUSIVE);
}

// One stream's writer and the topic handle it was made on (members go in
// reverse: the writer first).
struct StreamWriter {
  Entity topic, writer;
};

} // namespace

struct PreviewPublisher::Entities {
  std::map<std::string, StreamWriter> writers;
};

PreviewPublisher::PreviewPublisher(Participant& participant, StrengthOf strength_of)
    : participant_(participant), strength_of_(std::move(strength_of)),
      e_(std::make_unique<Entities>()) {}

PreviewPublisher::~PreviewPublisher() = default;

int32_t PreviewPublisher::writer(const std::string& stream_id) {
  auto it = e_->writers.find(stream_id);
  if (it != e_->writers.end())
    return it->second.writer.get();
  StreamWriter w;
  w.topic = Entity(create_preview_topic(participant_.handle(), stream_id));
  Qos q;
  preview_qos(q.q);
  dds_qset_ownership_strength(q.q, strength_of_ ? strength_of_(stream_id)
                                                : QosParams{}.ownership_strength);
  w.writer = Entity(check(dds_create_writer(participant_.handle(), w.topic.get(), q.q, nullptr),
                          "create Preview writer for " + stream_id));
  return e_->writers.emplace(stream_id, std::move(w)).first->second.writer.get();
}

void PreviewPublisher::forget(const std::string& stream_id) {
  std::lock_guard lock(mu_);
  e_->writers.erase(stream_id);
}

size_t PreviewPublisher::writers() const {
  std::lock_guard lock(mu_);
  return e_->writers.size();
}

int PreviewPublisher::readers(const std::string& stream_id) {
  std::lock_guard lock(mu_);
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(writer(stream_id), &st) < 0)
    return 0;
  return int(st.current_count);
}

void PreviewPublisher::publish(const PreviewData& p) {
  const motiontrack_wire_Preview w = wire::to_wire(p);
  std::lock_guard lock(mu_);
  check(dds_write(writer(p.stream_id), &w), "write Preview");
}

namespace {

void on_preview(dds_entity_t reader, void* arg) {
  auto* self = static_cast<PreviewSubscription*>(arg);
  const Taken<motiontrack_wire_Preview, 4> taken(reader);
  for (int i = 0; i < taken.size(); ++i)
    if (taken.info(i).valid_data)
      self->deliver(wire::from_wire(taken[i]));
}

} // namespace

// The reader goes first (members in reverse), which waits for a listener
// call in progress.
struct PreviewSubscription::Entities {
  Entity topic, reader;
};

PreviewSubscription::PreviewSubscription(Participant& participant, const std::string& stream_id,
                                         Callback callback)
    : callback_(std::move(callback)), e_(std::make_unique<Entities>()) {
  e_->topic = Entity(create_preview_topic(participant.handle(), stream_id));
  Qos q;
  preview_qos(q.q);
  dds_listener_t* l = dds_create_listener(this);
  dds_lset_data_available(l, &on_preview);
  const dds_entity_t reader = dds_create_reader(participant.handle(), e_->topic.get(), q.q, l);
  dds_delete_listener(l);
  e_->reader = Entity(check(reader, "create Preview reader for " + stream_id));
}

PreviewSubscription::~PreviewSubscription() = default;

} // namespace motiontrack::net
