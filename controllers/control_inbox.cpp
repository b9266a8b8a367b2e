#include "controllers/control_inbox.hpp"

namespace cubism::controllers {

std::string_view to_string(DeviceKind kind) {
  switch (kind) {
    case DeviceKind::midi: return "midi";
    case DeviceKind::osc: return "osc";
    case DeviceKind::hid: return "hid";
  }
  return "?";
}

ControlInbox::ControlInbox(std::size_t capacity) : ring_(capacity == 0 ? 1 : capacity) {}

void ControlInbox::push(const DeviceEvent& event) {
  std::lock_guard lock(mutex_);
  if (count_ == ring_.size()) {
    head_ = (head_ + 1) % ring_.size();
    --count_;
    dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  ring_[(head_ + count_) % ring_.size()] = event;
  ++count_;
}

void ControlInbox::drain(std::vector<DeviceEvent>& out) {
  out.clear();
  std::lock_guard lock(mutex_);
  if (out.capacity() < count_) out.reserve(ring_.size());
  for (std::size_t i = 0; i < count_; ++i) out.push_back(ring_[(head_ + i) % ring_.size()]);
  head_ = 0;
  count_ = 0;
}

}  // namespace cubism::controllers
