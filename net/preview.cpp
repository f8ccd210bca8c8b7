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

// Best-effort keep-last 1 on both sides (see the header).
void preview_qos(dds_qos_t* q) {
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
}

} // namespace

PreviewPublisher::PreviewPublisher(Participant& participant) : participant_(participant) {}

PreviewPublisher::~PreviewPublisher() {
  for (const auto& [id, w] : writers_)
    dds_delete(w);
}

int32_t PreviewPublisher::writer(const std::string& stream_id) {
  auto it = writers_.find(stream_id);
  if (it != writers_.end())
    return it->second;
  const dds_entity_t topic = create_preview_topic(participant_.handle(), stream_id);
  Qos q;
  preview_qos(q.q);
  const dds_entity_t w = check(dds_create_writer(participant_.handle(), topic, q.q, nullptr),
                               "create Preview writer for " + stream_id);
  writers_.emplace(stream_id, w);
  return w;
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

PreviewSubscription::PreviewSubscription(Participant& participant, const std::string& stream_id,
                                         Callback callback)
    : callback_(std::move(callback)) {
  topic_ = create_preview_topic(participant.handle(), stream_id);
  Qos q;
  preview_qos(q.q);
  dds_listener_t* l = dds_create_listener(this);
  dds_lset_data_available(l, &on_preview);
  reader_ = dds_create_reader(participant.handle(), topic_, q.q, l);
  dds_delete_listener(l);
  check(reader_, "create Preview reader for " + stream_id);
}

PreviewSubscription::~PreviewSubscription() {
  dds_delete(reader_); // waits for a listener call in progress to finish
  dds_delete(topic_);
}

} // namespace motiontrack::net
