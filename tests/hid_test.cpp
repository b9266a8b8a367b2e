// HID input: selectors, device names and listings, and HidInput's read thread
// over a fake backend serving recorded gamepad reports, through the inbox and
// the router to parameters and actions, across an unplug and replug. Also the
// real hidapi backend, which must list this machine's devices (often none)
// without failing.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "controllers/bindings.hpp"
#include "controllers/control_inbox.hpp"
#include "controllers/control_router.hpp"
#include "controllers/hid_input.hpp"
#include "live/style.hpp"

namespace cubism {
namespace {

using namespace controllers;
using Report = std::vector<std::uint8_t>;

// The built-in gamepad layout: left_x, left_y, right_x, right_y, buttons 1..8, buttons 9..16.
const Report kRest = {128, 128, 128, 128, 0, 0};

// Devices that come and go on command. Reports queued for a device are read
// by whichever handle has it open; unplugging fails that handle's reads for
// good, as with a real device, even once the device is plugged in again.
class FakeHid final : public HidBackend {
 public:
  void add(HidDeviceInfo info) {
    std::lock_guard lock(mutex_);
    devices_[info.path].info = std::move(info);
  }
  void queue(const std::string& path, std::initializer_list<Report> reports) {
    {
      std::lock_guard lock(mutex_);
      for (const Report& r : reports) devices_.at(path).reports.push_back(r);
    }
    changed_.notify_all();
  }
  void unplug(const std::string& path) {
    {
      std::lock_guard lock(mutex_);
      Device& d = devices_.at(path);
      d.listed = false;
      d.reports.clear();
      ++d.generation;
    }
    changed_.notify_all();
  }
  void plug(const std::string& path) {
    std::lock_guard lock(mutex_);
    devices_.at(path).listed = true;
  }
  // open() fails with `error` until refuse("") again.
  void refuse(const std::string& path, std::string error) {
    std::lock_guard lock(mutex_);
    devices_.at(path).refusal = std::move(error);
  }
  int opens(const std::string& path) const {
    std::lock_guard lock(mutex_);
    return devices_.at(path).opens;
  }
  int enumerations() const {
    std::lock_guard lock(mutex_);
    return enumerations_;
  }

  std::vector<HidDeviceInfo> enumerate(std::string& error) override {
    std::lock_guard lock(mutex_);
    error.clear();
    ++enumerations_;
    std::vector<HidDeviceInfo> out;
    for (const auto& [path, d] : devices_)
      if (d.listed) out.push_back(d.info);
    return out;
  }

  std::unique_ptr<HidHandle> open(const HidDeviceInfo& device, std::string& error) override {
    std::lock_guard lock(mutex_);
    const auto found = devices_.find(device.path);
    if (found == devices_.end() || !found->second.listed) {
      error = "no such device";
      return nullptr;
    }
    if (!found->second.refusal.empty()) {
      error = found->second.refusal;
      return nullptr;
    }
    ++found->second.opens;
    return std::make_unique<Handle>(*this, device.path, found->second.generation);
  }

 private:
  struct Device {
    HidDeviceInfo info;
    std::deque<Report> reports;
    bool listed = true;
    int generation = 0;
    int opens = 0;
    std::string refusal;
  };

  class Handle final : public HidHandle {
   public:
    Handle(FakeHid& hid, std::string path, int generation)
        : hid_(hid), path_(std::move(path)), generation_(generation) {}
    int read(std::uint8_t* buffer, std::size_t capacity, int timeout_ms) override {
      std::unique_lock lock(hid_.mutex_);
      Device& d = hid_.devices_.at(path_);
      hid_.changed_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                             [&] { return d.generation != generation_ || !d.reports.empty(); });
      if (d.generation != generation_) return -1;
      if (d.reports.empty()) return 0;
      const Report report = d.reports.front();
      d.reports.pop_front();
      const std::size_t n = std::min(report.size(), capacity);
      std::copy(report.begin(), report.begin() + static_cast<std::ptrdiff_t>(n), buffer);
      return static_cast<int>(n);
    }

   private:
    FakeHid& hid_;
    std::string path_;
    int generation_;
  };

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::string, Device> devices_;
  int enumerations_ = 0;
};

HidDeviceInfo pad(std::string path, std::string serial = "pad-1") {
  HidDeviceInfo info;
  info.vendor_id = 0x054c;
  info.product_id = 0x05c4;
  info.serial = std::move(serial);
  info.product = "Wireless Controller";
  info.manufacturer = "Sony Computer Entertainment";
  info.path = std::move(path);
  return info;
}

Bindings parse(const std::string& text) {
  Bindings b;
  EXPECT_EQ(parse_bindings(text, "test.toml", b), "");
  return b;
}

// The frame loop's side: the mosaic's parameters, a router and its inbox.
struct Rig {
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  ControlInbox inbox{256};
  std::unique_ptr<ControlRouter> router;
  std::vector<DeviceEvent> events;
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;     // of the last frame
  std::vector<Action> all_actions; // since the start

  explicit Rig(const std::string& bindings) {
    style->declare(params);
    router = std::make_unique<ControlRouter>(params);
    EXPECT_EQ(router->set_bindings(parse(bindings)), "");
  }
  double value(const char* name) const { return params.value(*params.find(name)); }
  double at_unit(const char* name, double unit) const { return params.from_unit(*params.find(name), unit); }
  // One frame: everything in the inbox through the router into the parameters.
  void frame() {
    inbox.drain(events);
    for (const DeviceEvent& e : events) router->handle(e, -1, e.arrival_ns);
    router->apply(0, applied, actions);
    all_actions.insert(all_actions.end(), actions.begin(), actions.end());
  }
};

// Runs frames (when given a rig) until `condition` holds or 5 s pass.
template <typename Condition>
bool eventually(Condition condition, Rig* rig = nullptr) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::chrono::steady_clock::now() < deadline) {
    if (rig) rig->frame();
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

// Every report the input has read so far has reached the parameters.
bool caught_up(const HidInput& input, std::uint64_t reports, Rig& rig) {
  return eventually([&] { return input.reports() >= reports; }) && (rig.frame(), input.reports() == reports);
}

constexpr HidInputOptions kFast{5, 20};

// ---- selectors and names

TEST(HidSelector, ReadsVendorProductAndSerial) {
  HidSelector s;
  ASSERT_EQ(parse_hid_selector("046d:c21d", s), "");
  EXPECT_EQ(s.vendor_id, 0x046d);
  EXPECT_EQ(s.product_id, 0xc21d);
  EXPECT_EQ(s.serial, "");
  EXPECT_EQ(s.text(), "046d:c21d");
  ASSERT_EQ(parse_hid_selector("054C:5C4:AbC:9", s), "");
  EXPECT_EQ(s.product_id, 0x05c4);
  EXPECT_EQ(s.serial, "AbC:9") << "the serial is the rest, case kept";
  EXPECT_EQ(s.text(), "054c:05c4:AbC:9");
  EXPECT_TRUE(s.matches(pad("/p", "AbC:9")));
  EXPECT_FALSE(s.matches(pad("/p", "abc:9")));
  const HidSelector any{0x054c, 0x05c4, ""};
  EXPECT_TRUE(any.matches(pad("/p", "anything")));
}

TEST(HidSelector, MalformedTextIsOneLineAndLeavesTheSelector) {
  for (const char* text : {"", "gamepad", "046d", "046dc21d", ":c21d", "046d:", "046d:c21dx", "12345:0001",
                           "046d:-21d", "0x46:c21d", "046d:c21d:", "046d:c2\n1d"}) {
    HidSelector s{1, 2, "kept"};
    const std::string error = parse_hid_selector(text, s);
    EXPECT_FALSE(error.empty()) << text;
    EXPECT_EQ(error.find('\n'), std::string::npos) << "one line: " << error;
    EXPECT_EQ(s.text(), "0001:0002:kept") << text;
  }
  HidSelector s;
  EXPECT_EQ(parse_hid_selector("gamepad", s),
            "expected vendor:product[:serial] in hex, like 054c:05c4, not 'gamepad'");
}

// A selector echoed in a message is cut short; a serial written back to a
// bindings file is quoted as TOML, whatever it holds.
TEST(HidSelector, LongTextIsQuotedShortAndAnySerialRoundTrips) {
  HidSelector selector;
  const std::string error = parse_hid_selector(std::string(1 << 20, 'z'), selector);
  EXPECT_NE(error.find("zzzz..."), std::string::npos) << error.substr(0, 200);
  EXPECT_LT(error.size(), 200u);
  Bindings bindings;
  ASSERT_EQ(parse_bindings("[[binding]]\nhid = \"054c:05c4:a\\\"b\\\\c\"\nfield = \"left_x\"\nparam = \"mosaic.zoom\"\n"
                           "range = [0.1, 0.7]\n",
                           "b.toml", bindings),
            "");
  Bindings again;
  ASSERT_EQ(parse_bindings(format_bindings(bindings), "again.toml", again), "") << format_bindings(bindings);
  ASSERT_EQ(again.list.size(), 1u);
  EXPECT_EQ(again.list[0].hid_device, "054c:05c4:a\"b\\c");
  EXPECT_EQ(again.list[0].range_low, 0.1);
  EXPECT_EQ(again.list[0].range_high, 0.7);
}

TEST(HidSelector, BindingsKeepTheFormDeviceEventsUse) {
  // Upper-case hex used to parse and then never match a device.
  Rig rig("[[binding]]\nhid = \"054C:05C4\"\nfield = \"left_x\"\nparam = \"mosaic.rotation\"\npickup = false\n"
          "[[binding]]\nhid = \"54c:5c4:Pad-1\"\nfield = \"right_x\"\nparam = \"mosaic.offset_x\"\npickup = false\n");
  ASSERT_EQ(rig.router->bindings().list.size(), 2u);
  EXPECT_EQ(rig.router->bindings().list[0].hid_device, "054c:05c4");
  EXPECT_EQ(rig.router->bindings().list[1].hid_device, "054c:05c4:Pad-1");
  EXPECT_EQ(hid_selectors(rig.router->bindings()), (std::vector<std::string>{"054c:05c4", "054c:05c4:Pad-1"}));
  DeviceEvent e;
  e.kind = DeviceKind::hid;
  e.device.assign(hid_device_name(pad("/p", "Pad-1")));
  const Report report = {255, 128, 0, 128, 0, 0};
  std::copy(report.begin(), report.end(), e.bytes.begin());
  e.byte_count = 6;
  rig.inbox.push(e);
  rig.frame();
  EXPECT_DOUBLE_EQ(rig.value("mosaic.rotation"), 180.0);
  EXPECT_DOUBLE_EQ(rig.value("mosaic.offset_x"), -1.0);

  Bindings out;
  const std::string error =
      parse_bindings("[[binding]]\nhid = \"054c:05c4junk\"\nfield = \"left_x\"\nparam = \"a.b\"\n", "t.toml", out);
  EXPECT_EQ(error.rfind("t.toml:2:7: hid: expected vendor:product", 0), 0u) << error;
}

TEST(HidNames, DeviceNamesAndListing) {
  EXPECT_EQ(hid_device_name(pad("/p")), "054c:05c4:pad-1");
  EXPECT_EQ(hid_device_name(pad("/p", "")), "054c:05c4");

  FakeHid hid;
  EXPECT_EQ(describe_hid_devices(hid), "no HID devices");
  hid.add(pad("/dev/hidraw0"));
  hid.add(pad("/dev/hidraw1"));  // a second interface of the same pad: listed once
  HidDeviceInfo bare;
  bare.vendor_id = 0x16c0;
  bare.product_id = 0x0486;
  bare.path = "/dev/hidraw2";
  hid.add(bare);
  EXPECT_EQ(describe_hid_devices(hid),
            "054c:05c4:pad-1 'Wireless Controller' by 'Sony Computer Entertainment'\n16c0:0486");
}

TEST(HidNames, WideStringsBecomeUtf8) {
  EXPECT_EQ(utf8_from_wide(L"Manette \u00e9\u4e2d\U0001F3AE"), "Manette \xc3\xa9\xe4\xb8\xad\xf0\x9f\x8e\xae");
  std::wstring bad = L"a";
  bad.push_back(static_cast<wchar_t>(0xd800));
  EXPECT_EQ(utf8_from_wide(bad), "a\xef\xbf\xbd");
  EXPECT_EQ(utf8_from_wide(L""), "");
}

// ---- the read thread

TEST(HidInput, ReportsArriveAsTheyCame) {
  FakeHid hid;
  hid.add(pad("/fake/0", ""));
  ControlInbox inbox(16);
  HidInput input(hid, inbox, {"054c:05c4"}, kFast);
  const auto before = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now().time_since_epoch()).count();
  hid.queue("/fake/0", {{1, 2, 3}, Report(70, 7)});
  ASSERT_TRUE(eventually([&] { return input.reports() == 2; }));
  std::vector<DeviceEvent> events;
  inbox.drain(events);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].kind, DeviceKind::hid);
  EXPECT_EQ(events[0].device.view(), "054c:05c4");
  EXPECT_EQ(events[0].bytes_view(), std::string_view("\x01\x02\x03", 3));
  EXPECT_FALSE(events[0].truncated);
  EXPECT_GE(events[0].arrival_ns, before);
  EXPECT_TRUE(events[1].truncated) << "a 70-byte report is more than an event holds";
  EXPECT_EQ(events[1].byte_count, DeviceEvent::kMaxBytes);
  EXPECT_EQ(input.states(), (std::vector<std::string>{"054c:05c4 opened ('Wireless Controller')"}));
}

TEST(HidInput, SticksDriveParametersAndTheDeadZoneHoldsTheCentre) {
  Rig rig("[[binding]]\nhid = \"054c:05c4\"\nfield = \"left_x\"\ndead_zone = 0.05\nparam = \"mosaic.rotation\"\n"
          "pickup = false\n"
          "[[binding]]\nhid = \"054c:05c4\"\nfield = \"right_x\"\nparam = \"mosaic.offset_x\"\npickup = false\n");
  FakeHid hid;
  hid.add(pad("/fake/0"));
  HidInput input(hid, rig.inbox, hid_selectors(rig.router->bindings()), kFast);

  hid.queue("/fake/0", {kRest, {255, 128, 64, 128, 0, 0}});
  ASSERT_TRUE(caught_up(input, 2, rig));
  EXPECT_DOUBLE_EQ(rig.value("mosaic.rotation"), 180.0);
  EXPECT_DOUBLE_EQ(rig.value("mosaic.offset_x"), rig.at_unit("mosaic.offset_x", 64.0 / 255.0));

  // A stick let go rests a count off centre: the dead zone holds it at the
  // mean; the axis without one shows the offset.
  hid.queue("/fake/0", {{129, 128, 129, 128, 0, 0}});
  ASSERT_TRUE(caught_up(input, 3, rig));
  EXPECT_DOUBLE_EQ(rig.value("mosaic.rotation"), 0.0);
  EXPECT_DOUBLE_EQ(rig.value("mosaic.offset_x"), rig.at_unit("mosaic.offset_x", 129.0 / 255.0));
  EXPECT_NE(rig.value("mosaic.offset_x"), 0.0);
  EXPECT_EQ(rig.router->counters().hid, 3u);
  EXPECT_EQ(rig.router->counters().bad, 0u);
}

TEST(HidInput, AButtonFiresItsActionOncePerPress) {
  Rig rig("[[binding]]\nhid = \"054c:05c4\"\nfield = \"button_1\"\naction = \"tap\"\n"
          "[[binding]]\nhid = \"054c:05c4\"\nfield = \"button_10\"\naction = \"freeze\"\n");
  FakeHid hid;
  hid.add(pad("/fake/0"));
  HidInput input(hid, rig.inbox, hid_selectors(rig.router->bindings()), kFast);
  // Press, hold while the stick moves, release, press again; button 10 pressed once.
  hid.queue("/fake/0", {kRest,
                        {128, 128, 128, 128, 0b1, 0},
                        {200, 128, 128, 128, 0b1, 0},
                        {255, 128, 128, 128, 0b1, 0b10},
                        {255, 128, 128, 128, 0, 0b10},
                        {128, 128, 128, 128, 0b1, 0},
                        {128, 128, 128, 128, 0b1, 0}});
  ASSERT_TRUE(caught_up(input, 7, rig));
  ASSERT_EQ(rig.all_actions.size(), 3u);
  EXPECT_EQ(rig.all_actions[0].kind, ActionKind::tap);
  EXPECT_EQ(rig.all_actions[1].kind, ActionKind::freeze);
  EXPECT_EQ(rig.all_actions[2].kind, ActionKind::tap);
}

TEST(HidInput, AnUnpluggedDeviceIsReopenedWhenItComesBack) {
  Rig rig("[[binding]]\nhid = \"054c:05c4\"\nfield = \"left_x\"\nparam = \"mosaic.rotation\"\npickup = false\n");
  FakeHid hid;
  hid.add(pad("/fake/0"));
  const auto start = std::chrono::steady_clock::now();
  HidInput input(hid, rig.inbox, {"054c:05c4"}, kFast);
  hid.queue("/fake/0", {{255, 128, 128, 128, 0, 0}});
  ASSERT_TRUE(caught_up(input, 1, rig));
  EXPECT_DOUBLE_EQ(rig.value("mosaic.rotation"), 180.0);
  EXPECT_EQ(input.open_devices(), 1u);

  hid.unplug("/fake/0");
  ASSERT_TRUE(eventually([&] { return input.read_errors() == 1 && input.open_devices() == 0; }));
  EXPECT_EQ(input.states(), (std::vector<std::string>{"054c:05c4 gone, waiting"}));
  // Gone from the list, it is looked for again and again, not opened.
  const int listed = hid.enumerations();
  ASSERT_TRUE(eventually([&] { return hid.enumerations() >= listed + 2; }));
  EXPECT_EQ(hid.opens("/fake/0"), 1);
  EXPECT_EQ(input.reopened(), 0u);

  hid.plug("/fake/0");
  hid.queue("/fake/0", {{0, 128, 128, 128, 0, 0}, {64, 128, 128, 128, 0, 0}});
  ASSERT_TRUE(eventually([&] { return input.reports() == 3; }));
  ASSERT_TRUE(caught_up(input, 3, rig));
  EXPECT_DOUBLE_EQ(rig.value("mosaic.rotation"), rig.at_unit("mosaic.rotation", 64.0 / 255.0));
  EXPECT_EQ(input.reopened(), 1u);
  EXPECT_EQ(input.read_errors(), 1u);
  EXPECT_EQ(hid.opens("/fake/0"), 2);
  EXPECT_EQ(input.states(), (std::vector<std::string>{"054c:05c4 opened ('Wireless Controller')"}));

  // Rescans back off: never more often than the interval allows.
  const auto elapsed_ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LE(hid.enumerations(), elapsed_ms / kFast.rescan_interval_ms + 2);
}

TEST(HidInput, ASerialChoosesAmongIdenticalDevices) {
  // The selector without serial comes first, yet the one with a serial picks
  // first, and its device then serves both.
  Rig rig("[[binding]]\nhid = \"054c:05c4\"\nfield = \"right_x\"\nparam = \"mosaic.offset_x\"\npickup = false\n"
          "[[binding]]\nhid = \"054c:05c4:B\"\nfield = \"left_x\"\nparam = \"mosaic.rotation\"\npickup = false\n");
  FakeHid hid;
  hid.add(pad("/fake/a", "A"));
  hid.add(pad("/fake/b", "B"));
  HidInput input(hid, rig.inbox, hid_selectors(rig.router->bindings()), kFast);
  hid.queue("/fake/b", {{0, 128, 255, 128, 0, 0}});
  ASSERT_TRUE(caught_up(input, 1, rig));
  EXPECT_DOUBLE_EQ(rig.value("mosaic.rotation"), -180.0);
  EXPECT_DOUBLE_EQ(rig.value("mosaic.offset_x"), 1.0);
  EXPECT_EQ(input.open_devices(), 1u);
  EXPECT_EQ(hid.opens("/fake/a"), 0);
  EXPECT_EQ(input.states(),
            (std::vector<std::string>{"054c:05c4 opened", "054c:05c4:B opened ('Wireless Controller')"}));
}

TEST(HidInput, ADeviceThatCannotBeOpenedIsRetried) {
  FakeHid hid;
  hid.add(pad("/fake/0"));
  hid.refuse("/fake/0", "Permission denied");
  ControlInbox inbox(16);
  HidInput input(hid, inbox, {"gamepad", "054C:05C4", "054c:05c4"}, kFast);
  ASSERT_TRUE(eventually([&] {
    return input.states() == std::vector<std::string>{"054c:05c4 cannot open: Permission denied, retrying"};
  })) << "malformed and repeated selectors are left out";
  hid.refuse("/fake/0", "");
  ASSERT_TRUE(eventually([&] { return input.open_devices() == 1; }));
  EXPECT_EQ(input.reopened(), 0u) << "a first open";
  EXPECT_EQ(input.states(), (std::vector<std::string>{"054c:05c4 opened ('Wireless Controller')"}));
}

TEST(HidInput, StopsAtOnceWhileWaitingOrReading) {
  for (const bool present : {false, true}) {
    FakeHid hid;
    if (present) hid.add(pad("/fake/0"));
    ControlInbox inbox(16);
    auto input = std::make_unique<HidInput>(hid, inbox, std::vector<std::string>{"054c:05c4"},
                                            HidInputOptions{50, 60'000});
    ASSERT_TRUE(eventually([&] { return hid.enumerations() == 1 && !input->states()[0].ends_with("starting"); }));
    EXPECT_EQ(input->open_devices(), present ? 1u : 0u);
    const auto start = std::chrono::steady_clock::now();
    input.reset();
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2)) << "present: " << present;
  }
}

// ---- the real devices

TEST(HidapiBackend, ListsThisMachinesDevicesWithoutError) {
  HidapiBackend hid;
  HidapiBackend second;  // hidapi is shared between instances
  std::string error = "unset";
  const std::vector<HidDeviceInfo> devices = hid.enumerate(error);
  EXPECT_EQ(error, "");
  for (const HidDeviceInfo& d : devices) EXPECT_FALSE(d.path.empty());
  const std::string listing = describe_hid_devices(second);
  if (devices.empty()) EXPECT_EQ(listing, "no HID devices");
  else EXPECT_NE(listing, "no HID devices");

  HidDeviceInfo missing;
  missing.path = "/dev/cubism-no-such-hidraw";
  EXPECT_EQ(hid.open(missing, error), nullptr);
  EXPECT_FALSE(error.empty());
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

}  // namespace
}  // namespace cubism
