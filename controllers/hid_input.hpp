#pragma once
// HID in through hidapi: a read thread opens the devices the bindings name,
// pushes every input report into the ControlInbox, and when a device is
// unplugged waits for it and reopens it. Devices are reached through a
// HidBackend, so tests serve recorded reports without hardware.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "controllers/control_inbox.hpp"

namespace cubism::controllers {

struct Bindings;

// One HID interface as the system lists it; a device with several interfaces
// is listed once per interface (each with its own path).
struct HidDeviceInfo {
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;        // UTF-8; empty when the device reports none
  std::string product;       // the product string, UTF-8; may be empty
  std::string manufacturer;  // UTF-8; may be empty
  std::string path;          // what HidBackend::open needs; valid while the device is plugged in
};

// An open device. One thread at a time uses it; destroying it closes the device.
class HidHandle {
 public:
  virtual ~HidHandle() = default;
  // Waits up to timeout_ms (0: not at all) for one input report and copies at
  // most `capacity` bytes of it into `buffer`. Returns the bytes copied, 0 when
  // none came in time, < 0 when the device is gone or failed: the handle is
  // then of no further use.
  virtual int read(std::uint8_t* buffer, std::size_t capacity, int timeout_ms) = 0;
};

// Lists and opens devices. enumerate and open may be called from several threads.
class HidBackend {
 public:
  virtual ~HidBackend() = default;
  // The devices present now; `error` is "" or one line when listing failed.
  virtual std::vector<HidDeviceInfo> enumerate(std::string& error) = 0;
  // nullptr, with `error` saying why, when the device cannot be opened (gone, no permission).
  virtual std::unique_ptr<HidHandle> open(const HidDeviceInfo& device, std::string& error) = 0;
};

// Whether this binary has hidapi (CUBISM_WITH_HID): without it HidapiBackend
// lists and opens nothing, its error line saying HID is not built in.
bool hidapi_built_in();

// The real devices, through hidapi's hidraw backend. hidapi is initialised
// when the first instance is made and released with the last one, so the
// handles any instance opened must be gone before the last instance goes.
class HidapiBackend final : public HidBackend {
 public:
  HidapiBackend();
  ~HidapiBackend() override;
  HidapiBackend(const HidapiBackend&) = delete;
  HidapiBackend& operator=(const HidapiBackend&) = delete;

  std::vector<HidDeviceInfo> enumerate(std::string& error) override;
  std::unique_ptr<HidHandle> open(const HidDeviceInfo& device, std::string& error) override;

 private:
  std::string init_error_;  // why hidapi could not start, or ""
};

// Which device a binding means: vendor and product, and a serial when one of
// several identical devices is wanted.
struct HidSelector {
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;  // empty: any device with this vendor and product

  bool matches(const HidDeviceInfo& device) const;
  // "vvvv:pppp" or "vvvv:pppp:serial", hex in lower case: the form bindings and device events use.
  std::string text() const;
};

// Reads "vvvv:pppp" or "vvvv:pppp:serial": one to four hex digits each (either
// case), the serial is the rest of the text, taken as it is. Returns "" or one
// line saying what is wrong; `out` is left untouched on failure.
std::string parse_hid_selector(std::string_view text, HidSelector& out);

// The distinct `hid` strings of the bindings, in the order first bound: what HidInput opens.
std::vector<std::string> hid_selectors(const Bindings& bindings);

// What a device event names a HID device by: "vvvv:pppp", or "vvvv:pppp:serial"
// when the device has a serial (a binding without serial matches either).
std::string hid_device_name(const HidDeviceInfo& device);

// One line per device, "vvvv:pppp[:serial] 'product' by 'manufacturer'", the
// first word as a binding's `hid` takes it; interfaces of one device that
// would print the same line print it once. "no HID devices" when there are
// none; the backend's error line when listing failed.
std::string describe_hid_devices(HidBackend& backend);

// UTF-8 from the wide strings hidapi returns (UTF-32 on Linux; UTF-16 pairs
// where wchar_t is 16 bits). Invalid code points become U+FFFD.
std::string utf8_from_wide(std::wstring_view text);

struct HidInputOptions {
  // The longest a read waits; shared between the open devices, so a report
  // waits at most about this long behind another device's read.
  int read_timeout_ms = 10;
  // How often a selector without its device rescans for it.
  int rescan_interval_ms = 500;
};

class HidInput {
 public:
  // Starts the read thread (none when `selectors` is empty). `backend` and
  // `inbox` must outlive this object. Selectors that do not parse are logged
  // and left out. The thread opens, for each selector, the first listed device
  // it matches (selectors with a serial choose first; a selector already
  // served by an open device opens nothing more).
  HidInput(HidBackend& backend, ControlInbox& inbox, const std::vector<std::string>& selectors,
           HidInputOptions options = {});
  // Stops and joins the read thread; the devices are closed on it.
  ~HidInput();
  HidInput(const HidInput&) = delete;
  HidInput& operator=(const HidInput&) = delete;

  // Any thread.
  std::uint64_t reports() const { return reports_.load(std::memory_order_relaxed); }
  // Opens of a selector's device after it had been open before (replugs).
  std::uint64_t reopened() const { return reopened_.load(std::memory_order_acquire); }
  // Failed reads; each closes its device.
  std::uint64_t read_errors() const { return read_errors_.load(std::memory_order_acquire); }
  std::size_t open_devices() const { return open_devices_.load(std::memory_order_acquire); }
  // One line per selector, as last logged: "046d:c21d opened ('Gamepad F310')",
  // "046d:c21d gone, waiting", "046d:c21d not found, waiting".
  std::vector<std::string> states() const;

 private:
  enum class SlotState : std::uint8_t { starting, waiting, open, gone, failing };
  struct Slot {
    HidSelector selector;
    std::string text;
    SlotState state = SlotState::starting;
    bool was_open = false;   // its device was open once: the next open is a reopen
    std::string last_error;  // the open failure last logged, so retries do not repeat it
  };
  struct Device;

  void run();
  // Opens what the unserved slots want. Read thread only.
  void scan(std::vector<std::unique_ptr<Device>>& devices);
  // Logs `line` and keeps it as the slot's state line.
  void set_state(std::size_t slot, SlotState state, std::string line);

  HidBackend& backend_;
  ControlInbox& inbox_;
  const HidInputOptions options_;
  std::vector<Slot> slots_;  // read thread only, after construction
  std::string enumerate_error_;

  mutable std::mutex state_mutex_;
  std::vector<std::string> states_;

  std::atomic<std::uint64_t> reports_ = 0;
  std::atomic<std::uint64_t> reopened_ = 0;
  std::atomic<std::uint64_t> read_errors_ = 0;
  std::atomic<std::size_t> open_devices_ = 0;

  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::atomic<bool> stopping_ = false;  // set under wake_mutex_, so a waiting thread cannot miss it
  std::thread thread_;
};

}  // namespace cubism::controllers
