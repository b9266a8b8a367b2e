#include "controllers/hid_input.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>

#ifndef CUBISM_WITH_HID
#error "CUBISM_WITH_HID (0 or 1) comes from CMakeLists.txt"
#endif
#if CUBISM_WITH_HID
#include <hidapi.h>
#endif

#include "capture/built_without.hpp"
#include "controllers/bindings.hpp"
#include "live/echo.hpp"
#include "live/log.hpp"

namespace cubism::controllers {

namespace {

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

#if CUBISM_WITH_HID
// hidapi keeps its last global error in one place: init, enumerate and open
// (and the error read after them) go through this lock.
std::mutex hidapi_mutex;
int hidapi_users = 0;
std::string hidapi_init_error;

std::string hidapi_error(hid_device* device) {
  const wchar_t* text = hid_error(device);
  return text ? utf8_from_wide(text) : "unknown error";
}

class HidapiHandle final : public HidHandle {
 public:
  explicit HidapiHandle(hid_device* device) : device_(device) {}
  ~HidapiHandle() override { hid_close(device_); }
  HidapiHandle(const HidapiHandle&) = delete;
  HidapiHandle& operator=(const HidapiHandle&) = delete;

  int read(std::uint8_t* buffer, std::size_t capacity, int timeout_ms) override {
    return hid_read_timeout(device_, buffer, capacity, timeout_ms);
  }

 private:
  hid_device* device_;
};
#endif

bool hex_field(std::string_view text, std::uint16_t& out) {
  if (text.empty() || text.size() > 4) return false;
  unsigned value = 0;
  for (const char c : text) {
    unsigned digit = 0;
    if (c >= '0' && c <= '9') digit = static_cast<unsigned>(c - '0');
    else if (c >= 'a' && c <= 'f') digit = static_cast<unsigned>(c - 'a' + 10);
    else if (c >= 'A' && c <= 'F') digit = static_cast<unsigned>(c - 'A' + 10);
    else return false;
    value = value * 16 + digit;
  }
  out = static_cast<std::uint16_t>(value);
  return true;
}

// The text as it can be quoted on one line of a message.
std::string printable(std::string_view text) { return live::shortened(text); }

void append_utf8(std::string& out, char32_t c) {
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xc0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3f));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xe0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
    out += static_cast<char>(0x80 | (c & 0x3f));
  } else {
    out += static_cast<char>(0xf0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3f));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
    out += static_cast<char>(0x80 | (c & 0x3f));
  }
}

}  // namespace

// ---- the hidapi backend

bool hidapi_built_in() { return CUBISM_WITH_HID; }

#if CUBISM_WITH_HID
HidapiBackend::HidapiBackend() {
  std::lock_guard lock(hidapi_mutex);
  if (hidapi_users++ == 0) {
    hidapi_init_error.clear();
    if (hid_init() != 0) hidapi_init_error = "HID: cannot start hidapi: " + hidapi_error(nullptr);
  }
  init_error_ = hidapi_init_error;
}

HidapiBackend::~HidapiBackend() {
  std::lock_guard lock(hidapi_mutex);
  if (--hidapi_users == 0) hid_exit();
}

std::vector<HidDeviceInfo> HidapiBackend::enumerate(std::string& error) {
  error = init_error_;
  std::vector<HidDeviceInfo> devices;
  if (!error.empty()) return devices;
  std::lock_guard lock(hidapi_mutex);
  // hidapi answers "none found" and a failure alike (NULL); both read as no devices.
  hid_device_info* list = hid_enumerate(0, 0);
  for (const hid_device_info* d = list; d; d = d->next) {
    HidDeviceInfo& info = devices.emplace_back();
    info.vendor_id = d->vendor_id;
    info.product_id = d->product_id;
    if (d->serial_number) info.serial = utf8_from_wide(d->serial_number);
    if (d->product_string) info.product = utf8_from_wide(d->product_string);
    if (d->manufacturer_string) info.manufacturer = utf8_from_wide(d->manufacturer_string);
    if (d->path) info.path = d->path;
  }
  hid_free_enumeration(list);
  return devices;
}

std::unique_ptr<HidHandle> HidapiBackend::open(const HidDeviceInfo& device, std::string& error) {
  error = init_error_;
  if (!error.empty()) return nullptr;
  std::lock_guard lock(hidapi_mutex);
  hid_device* handle = hid_open_path(device.path.c_str());
  if (!handle) {
    error = hidapi_error(nullptr);
    return nullptr;
  }
  return std::make_unique<HidapiHandle>(handle);
}
#else
// Built without hidapi (CUBISM_WITH_HID=OFF): no device is listed or opened, and each asking says why.
HidapiBackend::HidapiBackend()
    : init_error_("no HID: not built in (" + capture::built_without("hidapi", "CUBISM_WITH_HID") + ")") {}

HidapiBackend::~HidapiBackend() = default;

std::vector<HidDeviceInfo> HidapiBackend::enumerate(std::string& error) {
  error = init_error_;
  return {};
}

std::unique_ptr<HidHandle> HidapiBackend::open(const HidDeviceInfo&, std::string& error) {
  error = init_error_;
  return nullptr;
}
#endif

// ---- names

bool HidSelector::matches(const HidDeviceInfo& device) const {
  return device.vendor_id == vendor_id && device.product_id == product_id && (serial.empty() || device.serial == serial);
}

std::string HidSelector::text() const {
  char ids[10];
  std::snprintf(ids, sizeof ids, "%04x:%04x", vendor_id, product_id);
  return serial.empty() ? std::string(ids) : std::string(ids) + ":" + serial;
}

std::string parse_hid_selector(std::string_view text, HidSelector& out) {
  const auto wrong = [&] {
    return "expected vendor:product[:serial] in hex, like 054c:05c4, not '" + printable(text) + "'";
  };
  const std::size_t first = text.find(':');
  if (first == std::string_view::npos) return wrong();
  const std::string_view rest = text.substr(first + 1);
  const std::size_t second = rest.find(':');
  HidSelector selector;
  if (!hex_field(text.substr(0, first), selector.vendor_id) || !hex_field(rest.substr(0, second), selector.product_id))
    return wrong();
  if (second != std::string_view::npos) {
    selector.serial = std::string(rest.substr(second + 1));
    if (selector.serial.empty()) return "empty serial after vendor:product in '" + printable(text) + "'";
  }
  out = std::move(selector);
  return "";
}

std::vector<std::string> hid_selectors(const Bindings& bindings) {
  std::vector<std::string> out;
  for (const Binding& b : bindings.list)
    if (b.device == DeviceKind::hid && !b.hid_device.empty() &&
        std::find(out.begin(), out.end(), b.hid_device) == out.end())
      out.push_back(b.hid_device);
  return out;
}

std::string hid_device_name(const HidDeviceInfo& device) {
  return HidSelector{device.vendor_id, device.product_id, device.serial}.text();
}

std::string describe_hid_devices(HidBackend& backend) {
  std::string error;
  const std::vector<HidDeviceInfo> devices = backend.enumerate(error);
  if (!error.empty()) return error;
  std::vector<std::string> lines;
  for (const HidDeviceInfo& d : devices) {
    std::string line = hid_device_name(d);
    if (!d.product.empty()) line += " '" + printable(d.product) + "'";
    if (!d.manufacturer.empty()) line += " by '" + printable(d.manufacturer) + "'";
    if (std::find(lines.begin(), lines.end(), line) == lines.end()) lines.push_back(std::move(line));
  }
  if (lines.empty()) return "no HID devices";
  std::string out;
  for (const std::string& line : lines) out += (out.empty() ? "" : "\n") + line;
  return out;
}

std::string utf8_from_wide(std::wstring_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    char32_t c = static_cast<char32_t>(text[i]);
    if constexpr (sizeof(wchar_t) == 2) {
      if (c >= 0xd800 && c < 0xdc00 && i + 1 < text.size()) {
        const auto low = static_cast<char32_t>(text[i + 1]);
        if (low >= 0xdc00 && low < 0xe000) {
          c = 0x10000 + ((c - 0xd800) << 10) + (low - 0xdc00);
          ++i;
        }
      }
    }
    if ((c >= 0xd800 && c < 0xe000) || c > 0x10ffff) c = 0xfffd;
    append_utf8(out, c);
  }
  return out;
}

// ---- the read thread

struct HidInput::Device {
  HidDeviceInfo info;
  std::unique_ptr<HidHandle> handle;
  FixedString<64> name;  // as device events carry it; a serial too long for it is cut
};

HidInput::HidInput(HidBackend& backend, ControlInbox& inbox, const std::vector<std::string>& selectors,
                   HidInputOptions options)
    : backend_(backend), inbox_(inbox), options_(options) {
  for (const std::string& text : selectors) {
    Slot slot;
    if (const std::string error = parse_hid_selector(text, slot.selector); !error.empty()) {
      live::log_warning("HID: " + error + " (left out)");
      continue;
    }
    slot.text = slot.selector.text();
    if (std::any_of(slots_.begin(), slots_.end(), [&](const Slot& s) { return s.text == slot.text; })) continue;
    states_.push_back(slot.text + " starting");
    slots_.push_back(std::move(slot));
  }
  if (!slots_.empty()) thread_ = std::thread([this] { run(); });
}

HidInput::~HidInput() {
  {
    std::lock_guard lock(wake_mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::vector<std::string> HidInput::states() const {
  std::lock_guard lock(state_mutex_);
  return states_;
}

void HidInput::set_state(std::size_t slot, SlotState state, std::string line) {
  slots_[slot].state = state;
  if (state == SlotState::gone || state == SlotState::failing) live::log_warning("HID: " + line);
  else live::log_info("HID: " + line);
  std::lock_guard lock(state_mutex_);
  states_[slot] = std::move(line);
}

void HidInput::scan(std::vector<std::unique_ptr<Device>>& devices) {
  std::string error;
  const std::vector<HidDeviceInfo> listed = backend_.enumerate(error);
  if (error != enumerate_error_) {
    if (!error.empty()) live::log_warning(error);
    enumerate_error_ = error;
  }
  const auto served = [&](const Slot& slot) {
    return std::any_of(devices.begin(), devices.end(),
                       [&](const std::unique_ptr<Device>& d) { return slot.selector.matches(d->info); });
  };
  const auto is_open = [&](const HidDeviceInfo& info) {
    return std::any_of(devices.begin(), devices.end(),
                       [&](const std::unique_ptr<Device>& d) { return d->info.path == info.path; });
  };
  // Selectors with a serial choose first, so one without takes a device they left.
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      Slot& slot = slots_[i];
      if ((pass == 0) == slot.selector.serial.empty()) continue;
      if (served(slot)) {
        if (slot.state != SlotState::open) {
          slot.was_open = true;
          set_state(i, SlotState::open, slot.text + " opened");
        }
        continue;
      }
      const auto found = std::find_if(listed.begin(), listed.end(), [&](const HidDeviceInfo& info) {
        return slot.selector.matches(info) && !is_open(info);
      });
      if (found == listed.end()) {
        if (slot.state == SlotState::starting) set_state(i, SlotState::waiting, slot.text + " not found, waiting");
        continue;
      }
      std::string open_error;
      std::unique_ptr<HidHandle> handle = backend_.open(*found, open_error);
      if (!handle) {
        if (slot.state != SlotState::failing || open_error != slot.last_error) {
          slot.last_error = open_error;
          set_state(i, SlotState::failing, slot.text + " cannot open: " + printable(open_error) + ", retrying");
        }
        continue;
      }
      auto device = std::make_unique<Device>();
      device->info = *found;
      device->handle = std::move(handle);
      device->name.assign(hid_device_name(*found));
      devices.push_back(std::move(device));
      slot.last_error.clear();
      set_state(i, SlotState::open,
                slot.text + " opened" + (found->product.empty() ? "" : " ('" + printable(found->product) + "')"));
      // Counted once its state says so (as an unplug, below).
      if (slot.was_open) reopened_.fetch_add(1, std::memory_order_release);
      slot.was_open = true;
      open_devices_.store(devices.size(), std::memory_order_release);
    }
  }
}

void HidInput::run() {
  using Clock = std::chrono::steady_clock;
  // A report longer than an event holds is cut and marked; one byte more than
  // the event takes is enough to tell.
  std::array<std::uint8_t, DeviceEvent::kMaxBytes + 1> buffer{};
  constexpr int kDrainLimit = 64;  // reports taken from one device before the next gets its turn
  std::vector<std::unique_ptr<Device>> devices;
  devices.reserve(slots_.size());
  DeviceEvent event;
  event.kind = DeviceKind::hid;
  bool waiting = true;  // some selector has no device
  Clock::time_point next_scan = Clock::now();

  while (!stopping_.load(std::memory_order_relaxed)) {
    if (waiting && Clock::now() >= next_scan) {
      scan(devices);
      waiting = std::any_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.state != SlotState::open; });
      next_scan = Clock::now() + std::chrono::milliseconds(options_.rescan_interval_ms);
    }
    if (devices.empty()) {
      std::unique_lock lock(wake_mutex_);
      wake_.wait_until(lock, next_scan, [this] { return stopping_.load(); });
      continue;
    }
    const int timeout = std::max(1, options_.read_timeout_ms / static_cast<int>(devices.size()));
    for (std::size_t d = 0; d < devices.size();) {
      Device& device = *devices[d];
      int n = device.handle->read(buffer.data(), buffer.size(), timeout);
      for (int taken = 0; n > 0;) {
        const auto size = std::min(static_cast<std::size_t>(n), buffer.size());
        event.arrival_ns = steady_ns();
        event.device = device.name;
        event.truncated = size > DeviceEvent::kMaxBytes;
        event.byte_count = static_cast<std::uint8_t>(std::min(size, DeviceEvent::kMaxBytes));
        std::memcpy(event.bytes.data(), buffer.data(), event.byte_count);
        inbox_.push(event);
        reports_.fetch_add(1, std::memory_order_relaxed);
        if (++taken >= kDrainLimit || stopping_.load(std::memory_order_relaxed)) break;
        n = device.handle->read(buffer.data(), buffer.size(), 0);
      }
      if (n >= 0) {
        ++d;
        continue;
      }
      // Unplugged (or failed): close it, and the selectors it served wait for
      // it. The states are set before the counters say so: whoever sees the
      // counters sees the states too.
      const HidDeviceInfo info = std::move(device.info);
      devices.erase(devices.begin() + static_cast<std::ptrdiff_t>(d));
      for (std::size_t i = 0; i < slots_.size(); ++i) {
        Slot& slot = slots_[i];
        if (slot.state != SlotState::open || !slot.selector.matches(info)) continue;
        const bool still_served = std::any_of(devices.begin(), devices.end(), [&](const std::unique_ptr<Device>& o) {
          return slot.selector.matches(o->info);
        });
        if (!still_served) set_state(i, SlotState::gone, slot.text + " gone, waiting");
      }
      read_errors_.fetch_add(1, std::memory_order_release);
      open_devices_.store(devices.size(), std::memory_order_release);
      waiting = true;
      next_scan = Clock::now() + std::chrono::milliseconds(options_.rescan_interval_ms);
    }
  }
}

}  // namespace cubism::controllers
