// Controls: MIDI decoding, bindings files, the router (soft takeover, learn,
// coalescing, OSC addresses), HID report fields, tempo, the control log and
// its replay through `render`, and OSC over loopback UDP with liblo.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <lo/lo.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "app/controls.hpp"
#include "app/session.hpp"
#include "controllers/bindings.hpp"
#include "controllers/control_log.hpp"
#include "controllers/control_router.hpp"
#include "controllers/midi_message.hpp"
#include "controllers/osc_server.hpp"
#include "controllers/tempo.hpp"
#include "controllers/text_file.hpp"
#include "live/style.hpp"
#include "render/render_target.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using namespace controllers;

// The mosaic's parameters, as a run declares them.
struct MosaicParams {
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  MosaicParams() { style->declare(params); }
  live::ParamId id(const char* name) const { return *params.find(name); }
};

DeviceEvent midi(std::initializer_list<int> bytes, const char* port = "cubism") {
  DeviceEvent e;
  e.kind = DeviceKind::midi;
  e.device.assign(port);
  for (int b : bytes) e.bytes[e.byte_count++] = static_cast<std::uint8_t>(b);
  return e;
}

DeviceEvent osc(const char* address, double number) {
  DeviceEvent e;
  e.kind = DeviceKind::osc;
  e.address.assign(address);
  e.arguments[0].type = 'f';
  e.arguments[0].number = number;
  e.argument_count = 1;
  return e;
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

Bindings parse(const std::string& text) {
  Bindings b;
  const std::string error = parse_bindings(text, "test.toml", b);
  EXPECT_EQ(error, "");
  return b;
}

void apply(ControlRouter& router) {
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  router.apply(0, applied, actions);
}

// ---- MIDI decoding

// What a message quotes of a file: one line (the values are cut by
// live::shortened, tested with it in output_path_test), a library's prefix left out.
TEST(TextFile, AQuotedValueIsOneShortLine) {
  EXPECT_EQ(error_at("b.toml", 3, 7, "unexpected '\n'\x01"), "b.toml:3:7: unexpected '\\n'\\x01");
  EXPECT_EQ(library_message(std::string(200, 'a')), std::string(160, 'a') + "...");
  EXPECT_EQ(library_message("[json.exception.type_error.302] type must be string"), "type must be string");
  EXPECT_EQ(library_message("no prefix here"), "no prefix here");
  test::TempFolder dir("exists");
  EXPECT_EQ(check_exists(dir.path()), "");
  EXPECT_EQ(check_exists(dir.path() / "nothing"), "no file " + (dir.path() / "nothing").string());
  const std::string too_long = check_exists(dir.path() / std::string(300, 'n'));
  EXPECT_NE(too_long.find(": File name too long"), std::string::npos) << too_long;
}

TEST(MidiDecoder, DecodesEveryMessageKind) {
  MidiDecoder d;
  auto cc = d.decode(std::vector<std::uint8_t>{0xB2, 20, 127});
  ASSERT_TRUE(cc);
  EXPECT_EQ(cc->type, MidiType::control_change);
  EXPECT_EQ(cc->channel, 2);
  EXPECT_EQ(cc->number, 20);
  EXPECT_DOUBLE_EQ(cc->value, 1.0);
  auto on = d.decode(std::vector<std::uint8_t>{0x90, 36, 64});
  ASSERT_TRUE(on);
  EXPECT_EQ(on->type, MidiType::note_on);
  auto zero_velocity = d.decode(std::vector<std::uint8_t>{0x90, 36, 0});
  EXPECT_EQ(zero_velocity->type, MidiType::note_off);
  auto bend = d.decode(std::vector<std::uint8_t>{0xE0, 0x00, 0x40});
  EXPECT_EQ(bend->type, MidiType::pitch_bend);
  EXPECT_NEAR(bend->value, 0.5, 1e-4);
  auto program = d.decode(std::vector<std::uint8_t>{0xC0, 5});
  EXPECT_EQ(program->type, MidiType::program_change);
  EXPECT_EQ(program->number, 5);
  EXPECT_EQ(d.decode(std::vector<std::uint8_t>{0xF8})->type, MidiType::clock);
  EXPECT_EQ(d.decode(std::vector<std::uint8_t>{0xFA})->type, MidiType::start);
  EXPECT_EQ(d.decode(std::vector<std::uint8_t>{0xFC})->type, MidiType::stop);
  EXPECT_FALSE(d.decode(std::vector<std::uint8_t>{0xA0, 1, 2}));  // aftertouch: not ours
  EXPECT_FALSE(d.decode(std::vector<std::uint8_t>{0xB0, 20}));    // truncated
}

// Short, long and odd messages are refused, and counted as bad by the router.
TEST(MidiDecoder, MalformedMessagesAreRefusedAndCounted) {
  MidiDecoder d;
  using Bytes = std::vector<std::uint8_t>;
  for (const Bytes& bytes : {Bytes{}, Bytes{20, 127}, Bytes{0x90, 0x80, 0x7F}, Bytes{0x90, 36, 0xFF},
                             Bytes{0xB0, 1, 2, 3}, Bytes{0xC0}, Bytes{0xC0, 5, 6}, Bytes{0xE0, 0x00},
                             Bytes{0xF8, 1}}) {
    EXPECT_FALSE(d.decode(bytes)) << bytes.size() << " bytes";
    EXPECT_NE(midi_problem(bytes), "") << bytes.size() << " bytes";
  }
  EXPECT_EQ(midi_problem(Bytes{0xA0, 1, 2}), "") << "aftertouch: well formed, only not ours";
  EXPECT_EQ(midi_problem(Bytes{0xF0, 1, 2, 3, 4, 0xF7}), "") << "system exclusive: any length";

  MosaicParams m;
  ControlRouter router(m.params);
  router.handle(midi({0x90, 0x80, 0x7F}), -1, 0);
  router.handle(midi({0xB0, 20}), -1, 0);
  router.handle(midi({0xA0, 1, 2}), -1, 0);
  EXPECT_EQ(router.counters().bad, 2u);
}

TEST(MidiDecoder, PairsFourteenBitControllers) {
  MidiDecoder d;
  auto msb = d.decode(std::vector<std::uint8_t>{0xB0, 1, 0x40});
  EXPECT_TRUE(msb->in_pair);
  EXPECT_NEAR(msb->pair_value, (0x40 << 7) / 16383.0, 1e-12);  // an MSB resets the LSB
  auto lsb = d.decode(std::vector<std::uint8_t>{0xB0, 33, 0x7F});
  EXPECT_EQ(lsb->pair_number, 1);
  EXPECT_NEAR(lsb->pair_value, ((0x40 << 7) | 0x7F) / 16383.0, 1e-12);
}

// ---- bindings files

TEST(Bindings, ParsesEveryKindAndRoundTrips) {
  const Bindings b = parse(R"(
[[binding]]
midi = "cc"
channel = 2
number = 20
param = "mosaic.zoom"
range = [0.25, 0.75]
invert = true
curve = "exponential"
pickup = false

[[binding]]
midi = "cc"
number = 1
bits = 14
param = "mosaic.rotation"

[[binding]]
midi = "note"
number = 36
action = "preset"
target = "calm"

[[binding]]
hid = "054c:05c4"
field = "left_x"
dead_zone = 0.1
param = "mosaic.offset_x"

[[binding]]
hid = "046d:c21d"
offset = 3
bit = 4
width = 4
signed = true
min = -8
max = 7
param = "mosaic.scale"
)");
  ASSERT_EQ(b.list.size(), 5u);
  EXPECT_EQ(b.list[0].channel, 1);
  EXPECT_TRUE(b.list[0].invert);
  EXPECT_EQ(b.list[0].curve, ControlCurve::exponential);
  EXPECT_FALSE(b.list[0].pickup);
  EXPECT_EQ(b.list[1].bits, 14);
  EXPECT_EQ(b.list[2].action, ActionKind::preset);
  EXPECT_EQ(b.list[2].target, "calm");
  EXPECT_EQ(b.list[3].field.offset, 0);
  EXPECT_TRUE(b.list[3].field.centred);
  EXPECT_EQ(b.list[4].field.width, 4);
  EXPECT_TRUE(b.list[4].field.is_signed);

  Bindings again;
  ASSERT_EQ(parse_bindings(format_bindings(b), "again.toml", again), "");
  EXPECT_EQ(format_bindings(again), format_bindings(b));
}

TEST(Bindings, MalformedFilesNameLineAndColumnAndKeepTheLastGood) {
  Bindings kept = parse("[[binding]]\nmidi = \"cc\"\nnumber = 7\nparam = \"mosaic.zoom\"\n");
  struct Case {
    const char* text;
    const char* expected;
  };
  const Case cases[] = {
      {"[[binding]]\nmidi = \"cc\n", "test.toml:2:"},                                    // TOML syntax
      {"[[binding]]\nmidi = \"knob\"\nparam = \"a.b\"\n", "test.toml:2:8: midi: expected cc"},  // unknown kind
      {"[[binding]]\nmidi = \"cc\"\nnumber = 300\nparam = \"a.b\"\n", "test.toml:3:10: number: must be 0 .. 127"},
      {"[[binding]]\nmidi = \"cc\"\nnumber = 1\nparam = \"a.b\"\ncolour = 1\n", "test.toml:5:1: unknown key `colour`"},
      {"[[binding]]\nmidi = \"cc\"\nnumber = 40\nbits = 14\nparam = \"a.b\"\n", "test.toml:4:8: bits: 14-bit"},
      {"[[binding]]\nmidi = \"cc\"\nnumber = 1\n", "test.toml:1:1: a binding needs `param` or `action`"},
      {"[[binding]]\nhid = \"gamepad\"\nfield = \"left_x\"\nparam = \"a.b\"\n", "test.toml:2:7: hid: expected vendor:product"},
      {"[[binding]]\nmidi = \"cc\"\nnumber = 1\nparam = \"a.b\"\nrange = [0, 2]\n", "test.toml:5:9: range:"},
      {"[widgets]\n", "test.toml:1:2: unknown table `widgets`"},
      // Headers toml++ 3.3 asserts on instead of reporting (aborts in a build with assertions).
      {"[[[binding]]\nmidi = \"cc\"\n", "test.toml:1:1: a table header must start with a key"},
      {"[[binding]]\nmidi = \"cc\"\n  [=x]\n", "test.toml:3:3: a table header must start with a key"},
  };
  for (const Case& c : cases) {
    Bindings out = kept;
    const std::string error = parse_bindings(c.text, "test.toml", out);
    EXPECT_EQ(error.rfind(c.expected, 0), 0u) << "got: " << error << "\nfor: " << c.text;
    EXPECT_EQ(error.find('\n'), std::string::npos) << "one line";
    ASSERT_EQ(out.list.size(), 1u) << "the last good bindings stay";
    EXPECT_EQ(out.list[0].number, 7);
  }
}

TEST(TomlHeaders, OnlyHeadersThatStartWithAKeyPass) {
  using controllers::check_toml_headers;
  EXPECT_EQ(check_toml_headers("[[binding]]\n[ \"quoted\" ]\n  [[ a.b ]]\n['lit']\nx = [[1, 2], [3]]\n", "t"), "");
  EXPECT_EQ(check_toml_headers("s = \"\"\"\n[[[inside a string]]]\n\"\"\"\n", "t"), "");
  EXPECT_EQ(check_toml_headers("a = 1\n[[[a]]\n", "t"), "t:2:1: a table header must start with a key");
  EXPECT_EQ(check_toml_headers("[", "t"), "t:1:1: a table header must start with a key");
  EXPECT_EQ(check_toml_headers("[[=\n", "t"), "t:1:1: a table header must start with a key");
}

// Live, the watcher reads and parses the bindings file on its own thread;
// the frame loop's poll puts a good version in force and keeps the last good
// one when the file is broken.
TEST(Bindings, AWatchedFileIsReloadedOffTheFrameLoopAndABrokenOneKeepsTheLastGood) {
  test::TempFolder dir("watched-bindings");
  const auto path = dir.path() / "bindings.toml";
  write_file(path, "[[binding]]\nmidi = \"cc\"\nnumber = 7\nparam = \"mosaic.zoom\"\n");
  MosaicParams m;
  app::Controls controls(m.params);
  ASSERT_EQ(controls.load_bindings(path, true), "");
  auto after_a_look = [&] {  // polls until a look begun now has ended
    controls.poll_files(0.0);
    const std::uint64_t looks = controls.file_looks();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);  // a stall, not a timing
    while (controls.file_looks() < looks + 2 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    EXPECT_GE(controls.file_looks(), looks + 2) << "the watcher never looked";
    controls.poll_files(0.0);
  };
  auto rewrite = [&](const std::string& text) {
    const auto stamp = std::filesystem::last_write_time(path);
    write_file(path, text);
    std::filesystem::last_write_time(path, stamp + std::chrono::seconds(1));  // whatever the file system's resolution
  };
  after_a_look();
  ASSERT_EQ(controls.router().bindings().list.size(), 1u);
  EXPECT_EQ(controls.router().bindings().list[0].number, 7) << "unchanged: nothing reloaded";

  rewrite("[[binding]]\nmidi = \"cc\"\nnumber = 9\nparam = \"mosaic.zoom\"\n");
  after_a_look();
  ASSERT_EQ(controls.router().bindings().list.size(), 1u);
  EXPECT_EQ(controls.router().bindings().list[0].number, 9);

  rewrite("[[binding]]\nmidi = \"cc\n");
  after_a_look();
  ASSERT_EQ(controls.router().bindings().list.size(), 1u);
  EXPECT_EQ(controls.router().bindings().list[0].number, 9) << "the last good bindings stay";
}

TEST(Bindings, UnknownParameterIsNamedAndTheRestStayInForce) {
  MosaicParams m;
  ControlRouter router(m.params);
  const std::string error = router.set_bindings(parse(
      "[[binding]]\nmidi = \"cc\"\nnumber = 1\nparam = \"mosaic.nope\"\n\n"
      "[[binding]]\nmidi = \"cc\"\nnumber = 2\nparam = \"mosaic.zoom\"\n"));
  EXPECT_EQ(error, "binding at line 1: unknown parameter mosaic.nope");
  EXPECT_EQ(router.bindings().list.size(), 1u);
}

// ---- the router

// NaN passes `x < lo || x > hi`; every range check refuses it, and infinity.
TEST(Bindings, NanAndInfinityAreRefusedWhereverANumberGoes) {
  const char* head_midi = "[[binding]]\nmidi = \"cc\"\nnumber = 1\nparam = \"mosaic.zoom\"\n";
  const char* head_hid = "[[binding]]\nhid = \"054c:05c4\"\nparam = \"mosaic.zoom\"\n";
  struct Case {
    std::string text;
    const char* says;
  };
  const Case cases[] = {
      {std::string(head_midi) + "range = [nan, 1.0]\n", "range:"},
      {std::string(head_midi) + "range = [0.0, nan]\n", "range:"},
      {std::string(head_midi) + "range = [0.0, inf]\n", "range:"},
      {std::string(head_hid) + "field = \"left_x\"\ndead_zone = nan\n", "dead_zone:"},
      {std::string(head_hid) + "field = \"left_x\"\ndead_zone = -inf\n", "dead_zone:"},
      {std::string(head_hid) + "offset = 1\nmin = nan\nmax = 10\n", "min:"},
      {std::string(head_hid) + "offset = 1\nmin = 0\nmax = nan\n", "max:"},
      {std::string(head_hid) + "offset = 1\nmin = 0\nmax = inf\n", "max:"},
      {std::string(head_hid) + "offset = 1\nmin = -1e308\nmax = 1e308\n", "max:"},
      {std::string(head_hid) + "field = \"button_1x\"\n", "field:"},
      {std::string(head_midi) + std::string(100000, 'k') + " = 1\n", "unknown key `kkkk"},
  };
  for (const Case& c : cases) {
    Bindings out;
    const std::string error = parse_bindings(c.text, "b.toml", out);
    EXPECT_NE(error.find(c.says), std::string::npos) << "got: " << error.substr(0, 300) << "\nfor:\n" << c.text.substr(0, 200);
    EXPECT_LT(error.size(), 200u) << error.substr(0, 300);
  }
  // A field no file can make reads nothing, rather than shifting by a negative or 64-bit count.
  const std::uint8_t report[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  double position = -1.0;
  for (const HidField& field : {HidField{0, 0, 0}, HidField{0, 0, 64}, HidField{0, 9, 8}, HidField{-1, 0, 8},
                                HidField{0, 0, 8, false, 0.0, std::nan("")}, HidField{0, 0, 8, false, 5.0, 5.0}})
    EXPECT_FALSE(read_hid_field(field, 0.0, report, sizeof report, position)) << field.offset << " " << field.width;
  EXPECT_FALSE(read_hid_field(HidField{}, std::nan(""), report, sizeof report, position));
  EXPECT_EQ(position, -1.0);
}

TEST(Router, CcDrivesItsParameterThroughRangeInvertAndCurve) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\nmidi = \"cc\"\nnumber = 20\nparam = \"mosaic.rotation\"\npickup = false\n"
                            "range = [0.5, 1.0]\ninvert = true\n"));
  router.handle(midi({0xB0, 20, 0}), -1, 0);  // inverted: position 1 -> top of the range part
  apply(router);
  EXPECT_DOUBLE_EQ(m.params.value(m.id("mosaic.rotation")), 180.0);
  router.handle(midi({0xB0, 20, 127}), -1, 0);  // position 0 -> unit 0.5 -> 0 degrees
  apply(router);
  EXPECT_DOUBLE_EQ(m.params.value(m.id("mosaic.rotation")), 0.0);
  router.handle(midi({0xB1, 20, 0}), -1, 0);  // channel 2: no binding says any channel... it does (no channel key)
  apply(router);
  EXPECT_DOUBLE_EQ(m.params.value(m.id("mosaic.rotation")), 180.0);
}

TEST(Router, FourteenBitPairsSetFineValues) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\nmidi = \"cc\"\nnumber = 1\nbits = 14\nparam = \"mosaic.rotation\"\npickup = false\n"));
  router.handle(midi({0xB0, 1, 0x40}), -1, 0);
  router.handle(midi({0xB0, 33, 0x01}), -1, 0);
  apply(router);
  const double unit = ((0x40 << 7) | 1) / 16383.0;
  EXPECT_NEAR(m.params.value(m.id("mosaic.rotation")), -180.0 + 360.0 * unit, 1e-9);
}

TEST(Router, SoftTakeoverHoldsUntilTheKnobPassesTheValue) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\nmidi = \"cc\"\nnumber = 7\nparam = \"mosaic.rotation\"\n"));
  const live::ParamId rotation = m.id("mosaic.rotation");
  m.params.set(rotation, 90.0);  // unit 0.75: the knob is elsewhere
  for (int value : {10, 30, 60, 90}) {
    router.handle(midi({0xB0, 7, value}), -1, 0);
    apply(router);
    EXPECT_DOUBLE_EQ(m.params.value(rotation), 90.0) << "held at knob " << value;
  }
  EXPECT_EQ(router.counters().held_for_pickup, 4u);
  router.handle(midi({0xB0, 7, 100}), -1, 0);  // 100/127 = 0.787 passes 0.75: picked up
  apply(router);
  EXPECT_NEAR(m.params.value(rotation), -180.0 + 360.0 * 100 / 127.0, 1e-9);
  router.handle(midi({0xB0, 7, 20}), -1, 0);  // now it follows
  apply(router);
  EXPECT_NEAR(m.params.value(rotation), -180.0 + 360.0 * 20 / 127.0, 1e-9);
  // Someone else moves the parameter: the knob must pass it again.
  router.change(rotation, -90.0);
  apply(router);
  router.handle(midi({0xB0, 7, 100}), -1, 0);
  apply(router);
  EXPECT_DOUBLE_EQ(m.params.value(rotation), -90.0);
}

TEST(Router, LearnBindsTheNextControlThatMoves) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.learn(m.id("mosaic.zoom"));
  router.handle(midi({0xB3, 74, 64}), 12, 0);
  EXPECT_FALSE(router.learning());
  Binding learned;
  ASSERT_TRUE(router.take_learned(learned));
  EXPECT_EQ(learned.param, "mosaic.zoom");
  EXPECT_EQ(learned.number, 74);
  EXPECT_EQ(learned.channel, 3);
  EXPECT_FALSE(router.take_learned(learned)) << "handed over once";
  router.handle(midi({0xB3, 74, 127}), 13, 0);
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  router.apply(0, applied, actions);
  ASSERT_EQ(applied.size(), 1u);
  EXPECT_DOUBLE_EQ(applied[0].value, 4.0);  // the top of mosaic.zoom's range
  EXPECT_EQ(applied[0].cause, 13);
}

TEST(Router, AFloodCoalescesToTheLastValuePerParameter) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\nmidi = \"cc\"\nnumber = 1\nparam = \"mosaic.rotation\"\npickup = false\n"
                            "[[binding]]\nmidi = \"cc\"\nnumber = 2\nparam = \"mosaic.zoom\"\npickup = false\n"));
  for (int i = 0; i < 10000; ++i) router.handle(midi({0xB0, 1 + i % 2, i % 128}), i + 1, 0);
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  router.apply(0, applied, actions);
  ASSERT_EQ(applied.size(), 2u);  // one change per parameter
  EXPECT_EQ(applied[0].cause, 9999);
  EXPECT_NEAR(m.params.value(m.id("mosaic.rotation")), -180.0 + 360.0 * (9998 % 128) / 127.0, 1e-9);
  EXPECT_EQ(router.counters().coalesced, 9998u);
}

TEST(Router, NotesTriggerActionsOnce) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\nmidi = \"note\"\nnumber = 36\naction = \"freeze\"\n"
                            "[[binding]]\nmidi = \"note\"\nnumber = 38\naction = \"preset\"\ntarget = \"calm\"\n"));
  router.handle(midi({0x90, 36, 100}), -1, 0);
  router.handle(midi({0x80, 36, 0}), -1, 0);
  router.handle(midi({0x90, 38, 100}), -1, 0);
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  router.apply(0, applied, actions);
  ASSERT_EQ(actions.size(), 2u);
  EXPECT_EQ(actions[0].kind, ActionKind::freeze);
  EXPECT_EQ(actions[1].kind, ActionKind::preset);
  EXPECT_EQ(actions[1].target, "calm");
}

TEST(Router, OscAddressesNormalisedRawActionsAndBadOnes) {
  MosaicParams m;
  ControlRouter router(m.params);
  router.handle(osc("/cubism/mosaic/rotation", 0.75), -1, 0);
  apply(router);
  EXPECT_DOUBLE_EQ(m.params.value(m.id("mosaic.rotation")), 90.0);
  router.handle(osc("/cubism/mosaic/rotation/raw", -45.0), -1, 0);
  apply(router);
  EXPECT_DOUBLE_EQ(m.params.value(m.id("mosaic.rotation")), -45.0);
  router.handle(osc("/cubism/mosaic/zoom.var/raw", 0.5), -1, 0);
  apply(router);
  EXPECT_DOUBLE_EQ(m.params.value(m.id("mosaic.zoom.var")), 0.5);
  router.handle(osc("/cubism/freeze", 1), -1, 0);
  router.handle(osc("/cubism/tap", 0), -1, 0);
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  router.apply(0, applied, actions);
  ASSERT_EQ(actions.size(), 2u);
  EXPECT_EQ(actions[0].kind, ActionKind::freeze);
  EXPECT_EQ(actions[0].value, 1.0);
  EXPECT_EQ(actions[1].kind, ActionKind::tap);

  const std::uint64_t bad_before = router.counters().bad;
  router.handle(osc("/elsewhere/x", 1), -1, 0);               // not ours
  router.handle(osc("/cubism/mosaic/nope", 1), -1, 0);        // unknown parameter
  router.handle(osc("/cubism/b/mosaic/zoom", 1), -1, 0);      // layer b: not there until composition
  DeviceEvent text = osc("/cubism/mosaic/zoom", 0);
  text.arguments[0].type = 's';
  router.handle(text, -1, 0);                                 // wrong type
  DeviceEvent style = osc("/cubism/style", 1);                // style wants a string
  router.handle(style, -1, 0);
  EXPECT_EQ(router.counters().bad, bad_before + 5);
  std::vector<std::string> lines;
  router.for_each_monitor_line([&](std::string_view line) { lines.emplace_back(line); });
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back(), "bad: /cubism/style (expected /cubism/style s)");
}

// ---- HID

TEST(Hid, FieldsDeadZoneAndBindings) {
  HidField stick;
  ASSERT_TRUE(gamepad_field("left_x", stick));
  const std::uint8_t centre[6] = {128, 128, 128, 128, 0, 0};
  const std::uint8_t near_centre[6] = {140, 128, 128, 128, 0, 0};
  const std::uint8_t right[6] = {255, 128, 128, 128, 0b00000100, 0};
  double p = -1;
  ASSERT_TRUE(read_hid_field(stick, 0.1, centre, 6, p));
  EXPECT_DOUBLE_EQ(p, 0.5);
  ASSERT_TRUE(read_hid_field(stick, 0.1, near_centre, 6, p));
  EXPECT_DOUBLE_EQ(p, 0.5) << "inside the dead zone";
  ASSERT_TRUE(read_hid_field(stick, 0.1, right, 6, p));
  EXPECT_DOUBLE_EQ(p, 1.0);
  HidField button;
  ASSERT_TRUE(gamepad_field("button_3", button));
  ASSERT_TRUE(read_hid_field(button, 0.0, right, 6, p));
  EXPECT_DOUBLE_EQ(p, 1.0);
  EXPECT_FALSE(read_hid_field(button, 0.0, right, 4, p)) << "report too short";
  // A signed 4-bit field in the high nibble of byte 0.
  const HidField nibble{0, 4, 4, true, -8, 7, false};
  const std::uint8_t minus_eight[1] = {0x80};
  ASSERT_TRUE(read_hid_field(nibble, 0.0, minus_eight, 1, p));
  EXPECT_DOUBLE_EQ(p, 0.0);

  MosaicParams m;
  ControlRouter router(m.params);
  router.set_bindings(parse("[[binding]]\nhid = \"054c:05c4\"\nfield = \"left_x\"\ndead_zone = 0.1\n"
                            "param = \"mosaic.rotation\"\npickup = false\n"
                            "[[binding]]\nhid = \"054c:05c4\"\nfield = \"button_3\"\naction = \"tap\"\n"));
  DeviceEvent report;
  report.kind = DeviceKind::hid;
  report.device.assign("054c:05c4:serial-1");
  std::copy(right, right + 6, report.bytes.begin());
  report.byte_count = 6;
  router.handle(report, -1, 0);
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  router.apply(0, applied, actions);
  EXPECT_DOUBLE_EQ(m.params.value(m.id("mosaic.rotation")), 180.0);
  ASSERT_EQ(actions.size(), 1u);
  EXPECT_EQ(actions[0].kind, ActionKind::tap);
}

// ---- tempo

TEST(Tempo, TapAndMidiClock) {
  Tempo tempo;
  const std::int64_t beat = 500'000'000;  // 120 bpm
  for (int i = 0; i < 4; ++i) tempo.tap(i * beat);
  EXPECT_NEAR(tempo.bpm(), 120.0, 1e-9);
  EXPECT_NEAR(tempo.beats_at(3 * beat + beat / 4) - tempo.beats_at(3 * beat), 0.25, 1e-9);

  Tempo clock;
  clock.midi_start(0);
  const std::int64_t pulse = std::int64_t{1'000'000'000} * 60 / 90 / 24;  // 90 bpm
  for (int i = 1; i <= 48; ++i) clock.midi_clock(i * pulse);
  EXPECT_NEAR(clock.bpm(), 90.0, 0.1);
  EXPECT_NEAR(clock.beats_at(48 * pulse), 2.0, 1e-9);
  clock.midi_stop();
  EXPECT_NEAR(clock.beats_at(100 * pulse), 2.0, 1e-9) << "stopped clocks hold the phase";

  const Lfo square{LfoShape::square, 0.25, 2.0};
  EXPECT_EQ(square.value_at(0.5), 1.0);
  EXPECT_EQ(square.value_at(1.5), -1.0);
}

// ---- the control log and replay through render

app::SessionOptions render_options(const test::TempFolder& dir, const std::string& controls) {
  app::SessionOptions o;
  o.input = "synth:ball?frames=12";
  o.frames = 12;
  o.controls_file = controls;
  o.out = (dir.path() / "frames").string() + "/";
  return o;
}

std::vector<capture::PixelBuffer> render_frames(const app::SessionOptions& options) {
  std::vector<capture::PixelBuffer> frames;
  const app::SessionResult result =
      app::run_render(options, [&](app::FrameReport& r) { frames.push_back(r.target->read_back()); });
  EXPECT_EQ(result.exit_code, 0) << result.error;
  return frames;
}

TEST(Replay, ASliceEventStampedKChangesFrameKAndNotBefore) {
  test::TempFolder dir("replay");
  const auto log = dir.path() / "controls.jsonl";
  std::ofstream(log) << R"({"t": 6.0, "source": "param", "name": "mosaic.rotation", "value": 45})" << "\n";
  app::SessionOptions plain = render_options(dir, "");
  plain.out.clear();
  app::SessionOptions replayed = render_options(dir, log.string());
  replayed.out.clear();
  const auto a = render_frames(plain);
  const auto b = render_frames(replayed);
  ASSERT_EQ(a.size(), 12u);
  ASSERT_EQ(b.size(), 12u);
  for (int k = 0; k < 6; ++k) EXPECT_TRUE(std::isinf(test::psnr(a[k], b[k]))) << "frame " << k << " must not change";
  for (int k = 6; k < 12; ++k) EXPECT_LT(test::psnr(a[k], b[k]), 30.0) << "frame " << k << " must show the turn";
  // The same input and log rendered twice: identical frames.
  const auto c = render_frames(replayed);
  for (int k = 0; k < 12; ++k) EXPECT_TRUE(std::isinf(test::psnr(b[k], c[k]))) << "frame " << k;
}

TEST(Replay, DeviceEventsWithoutEffectsGoThroughTheBindings) {
  test::TempFolder dir("replay-midi");
  const auto bindings = dir.path() / "bindings.toml";
  std::ofstream(bindings) << "[[binding]]\nmidi = \"cc\"\nnumber = 20\nparam = \"mosaic.rotation\"\npickup = false\n";
  const auto by_hand = dir.path() / "midi.jsonl";
  std::ofstream(by_hand) << R"({"t": 3.0, "source": "midi", "port": "cubism", "bytes": [176, 20, 127]})" << "\n"
                         << R"({"t": 5.0, "source": "osc", "address": "/cubism/mosaic/rotation/raw", "args": [45]})"
                         << "\n";
  const auto as_params = dir.path() / "params.jsonl";
  std::ofstream(as_params) << R"({"t": 3.0, "source": "param", "name": "mosaic.rotation", "value": 180})" << "\n"
                           << R"({"t": 5.0, "source": "param", "name": "mosaic.rotation", "value": 45})" << "\n";
  app::SessionOptions midi_run = render_options(dir, by_hand.string());
  midi_run.out.clear();
  midi_run.bindings_file = bindings.string();
  app::SessionOptions param_run = render_options(dir, as_params.string());
  param_run.out.clear();
  const auto a = render_frames(midi_run);
  const auto b = render_frames(param_run);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_TRUE(std::isinf(test::psnr(a[k], b[k]))) << "frame " << k;
}

// A recorded show logs a style switch when it shows; one it gave up (asked
// for, then superseded before the style was ready) has only the OSC line
// that asked. Its render must not show that style at all, while a
// hand-written log (no frame lines) still switches on the OSC line itself.
TEST(Replay, ASwitchTheShowGaveUpIsNotShownByItsRender) {
  test::TempFolder dir("replay-superseded");
  const auto recorded = dir.path() / "recorded.jsonl";
  {
    // Each frame's events, then the frame presented, as live writes them.
    std::ofstream log(recorded);
    for (int k = 0; k < 12; ++k) {
      if (k == 3) log << R"({"t": 3.0, "source": "osc", "address": "/cubism/style", "args": ["voronoi"]})" << "\n";  // line 4: given up
      if (k == 5) log << R"({"t": 5.0, "source": "osc", "address": "/cubism/style", "args": ["timeslice"]})" << "\n";  // line 7
      if (k == 7) log << R"({"t": 7.0, "source": "action", "action": "style", "target": "timeslice", "cause": 7})" << "\n";
      log << R"({"t": )" << k << R"(.0, "source": "frame"})" << "\n";
    }
  }
  const auto by_hand = dir.path() / "by_hand.jsonl";
  std::ofstream(by_hand) << R"({"t": 3.0, "source": "osc", "address": "/cubism/style", "args": ["voronoi"]})" << "\n";
  app::SessionOptions plain = render_options(dir, "");
  plain.out.clear();
  plain.sets = {"mix.switch_time=0"};  // a cut: the switch shows whole in its frame
  app::SessionOptions show = plain;
  show.controls_file = recorded.string();
  app::SessionOptions hand = plain;
  hand.controls_file = by_hand.string();
  const auto a = render_frames(plain);
  const auto b = render_frames(show);
  const auto c = render_frames(hand);
  ASSERT_EQ(a.size(), 12u);
  ASSERT_EQ(b.size(), 12u);
  ASSERT_EQ(c.size(), 12u);
  for (int k = 0; k < 7; ++k) EXPECT_TRUE(std::isinf(test::psnr(a[k], b[k]))) << "frame " << k << ": still the first style";
  for (int k = 7; k < 12; ++k) EXPECT_FALSE(std::isinf(test::psnr(a[k], b[k]))) << "frame " << k << ": timeslice, as the show";
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isinf(test::psnr(a[k], c[k]))) << "frame " << k;
  for (int k = 3; k < 12; ++k) EXPECT_FALSE(std::isinf(test::psnr(a[k], c[k]))) << "frame " << k << ": a hand-written log switches on its OSC line";
}

TEST(Replay, MalformedLogsStopWithTheirLineNumber) {
  test::TempFolder dir("replay-bad");
  struct Case {
    const char* text;
    const char* expected;
  };
  const Case cases[] = {
      {"{\"t\": 1, \"source\": \"param\", \"name\": \"mosaic.zoom\", \"value\": 1}\n{oops\n", ":2: not JSON"},
      {"{\"source\": \"param\"}\n", ":1: missing \"t\""},
      {"{\"t\": 1, \"source\": \"param\", \"name\": \"mosaic.nope\", \"value\": 1}\n", ":1: unknown parameter mosaic.nope"},
      {"{\"t\": 1, \"source\": \"param\", \"name\": \"mosaic.zoom\", \"value\": 99}\n", ":1: mosaic.zoom: value out of range"},
      {"{\"t\": 1, \"source\": \"midi\", \"bytes\": [176, 300]}\n", ":1: \"bytes\" must hold integers"},
      {"{\"t\": 5, \"source\": \"osc\", \"address\": \"/x\"}\n{\"t\": 4, \"source\": \"osc\", \"address\": \"/x\"}\n",
       ":2: \"t\" goes back in time"},
      {"{\"t\": 1, \"source\": \"telepathy\"}\n", ":1: unknown source"},
  };
  int n = 0;
  for (const Case& c : cases) {
    const auto path = dir.path() / ("bad" + std::to_string(n++) + ".jsonl");
    std::ofstream(path) << c.text;
    app::SessionOptions o = render_options(dir, path.string());
    const app::SessionResult result = app::run_render(o);
    EXPECT_EQ(result.exit_code, 2);
    EXPECT_NE(result.error.find(path.string() + c.expected), std::string::npos) << result.error;
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "frames")) << "nothing written";
  }
}

// Whatever the JSON library throws (a number that overflows a double, a key
// of the wrong type) is one line naming the file and line, without the
// library's "[json.exception...]" prefix; a value quoted is cut short.
TEST(Replay, EveryLibraryExceptionIsOneLineNamingTheLine) {
  test::TempFolder dir("replay-throws");
  MosaicParams m;
  const std::string huge(100000, 'x');
  struct Case {
    std::string text;
    const char* expected;
  };
  const Case cases[] = {
      {"{\"t\": 1e999, \"source\": \"frame\"}\n", ":1: number overflow"},
      {"{\"t\": 1, \"source\": \"frame\"}\n{\"t\": 2, \"source\": \"param\", \"name\": \"mosaic.zoom\", \"value\": -1e999}\n",
       ":2: number overflow"},
      {"{\"t\": 1, \"source\": \"action\", \"action\": 5}\n", ":1: \"action\" must be one of"},
      {"{\"t\": 1, \"source\": \"action\", \"action\": \"freeze\", \"value\": \"on\"}\n", ":1: \"value\" must be a number"},
      {"{\"t\": 1, \"source\": \"midi\", \"port\": 5, \"bytes\": [176, 1, 1]}\n", ":1: \"port\" must be a string"},
      {"{\"t\": 1, \"source\": \"midi\", \"bytes\": [4294967472, 20, 1]}\n", ":1: \"bytes\" must hold integers 0 .. 255"},
      {"{\"t\": 1, \"source\": \"osc\", \"address\": \"/x\"}\n"
       "{\"t\": 1, \"source\": \"action\", \"action\": \"tap\", \"cause\": 18446744073709551615}\n",
       ":2: \"cause\" must name an earlier line"},
      {"{\"t\": 1, \"source\": \"" + huge + "\"}\n", ":1: unknown source \"xxxxxxxx"},
      {"{\"t\": 1, \"source\": \"param\", \"name\": \"" + huge + "\", \"value\": 1}\n", ":1: unknown parameter xxxx"},
  };
  int n = 0;
  for (const Case& c : cases) {
    const auto path = dir.path() / ("throws" + std::to_string(n++) + ".jsonl");
    std::ofstream(path) << c.text;
    std::vector<LoggedEvent> events;
    std::string error;
    EXPECT_NO_THROW(error = read_control_log(path, m.params, events)) << c.text.substr(0, 120);
    EXPECT_NE(error.find(path.string() + c.expected), std::string::npos) << error.substr(0, 300);
    EXPECT_EQ(error.find("json.exception"), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    EXPECT_LT(error.size(), path.string().size() + 200) << "the value cut short: " << error.substr(0, 300);
    EXPECT_TRUE(events.empty());
  }
}

// What `live --record-controls` writes, `render --controls` reads: a value or
// time that is not finite is never written (dropped, counted), bytes that are
// not UTF-8 become U+FFFD, an argument live refused is null.
TEST(ControlLog, WhatTheWriterWritesTheReaderReads) {
  test::TempFolder dir("log-round-trip");
  MosaicParams m;
  const auto path = dir.path() / "controls.jsonl";
  ControlLogWriter writer;
  ASSERT_EQ(writer.open(path), "");
  const live::ParamSpec& zoom = m.params.spec(m.id("mosaic.zoom"));
  DeviceEvent nan_osc = osc("/cubism/mosaic/zoom", std::nan(""));
  DeviceEvent odd_osc = osc("/cubism/\xff\xfe/zoom\x01", 0.5);
  odd_osc.arguments[1].type = 's';
  odd_osc.arguments[1].text.assign("caf\xc3\xa9 \xe2\x82");  // a character cut in the middle
  odd_osc.arguments[2].type = '?';                          // a blob
  odd_osc.argument_count = 3;
  DeviceEvent odd_midi = midi({0xB0, 20, 127}, "port \xc0\xaf overlong");
  odd_midi.truncated = true;
  DeviceEvent inf_osc = osc("/cubism/mosaic/zoom/raw", INFINITY);
  EXPECT_EQ(writer.device(1.0, nan_osc), 1);
  EXPECT_EQ(writer.param(1.0, zoom, std::nan(""), 1), -1) << "dropped";
  EXPECT_EQ(writer.param(1.0, zoom, 1.5, 1), 2);
  EXPECT_EQ(writer.device(2.0, odd_osc), 3);
  EXPECT_EQ(writer.device(2.0, odd_midi), 4);
  EXPECT_EQ(writer.device(2.5, inf_osc), 5);
  EXPECT_EQ(writer.frame(INFINITY), -1) << "dropped";
  EXPECT_EQ(writer.frame(std::nan("")), -1) << "dropped";
  EXPECT_EQ(writer.frame(3.0), 6);
  EXPECT_EQ(writer.dropped(), 3u);
  writer.close();

  std::ifstream file(path);
  std::string line;
  int lines = 0;
  while (std::getline(file, line)) {
    ++lines;
    EXPECT_TRUE(nlohmann::json::accept(line)) << "valid JSON: " << line;
    EXPECT_EQ(line.find("nan"), std::string::npos) << line;
    EXPECT_EQ(line.find("inf"), std::string::npos) << line;
  }
  EXPECT_EQ(lines, 6);

  std::vector<LoggedEvent> events;
  ASSERT_EQ(read_control_log(path, m.params, events), "");
  ASSERT_EQ(events.size(), 6u);
  EXPECT_EQ(events[0].device.arguments[0].type, '?') << "a NaN is refused in the replay as it was live";
  EXPECT_EQ(events[1].value, 1.5);
  EXPECT_EQ(events[2].device.address, "/cubism/\xef\xbf\xbd\xef\xbf\xbd/zoom\x01");
  EXPECT_EQ(events[2].device.arguments[1].text, "caf\xc3\xa9 \xef\xbf\xbd\xef\xbf\xbd");
  EXPECT_EQ(events[2].device.arguments[2].type, '?');
  EXPECT_EQ(events[3].device.device, "port \xef\xbf\xbd\xef\xbf\xbd overlong");
  EXPECT_TRUE(events[3].device.truncated);
  EXPECT_EQ(events[4].device.arguments[0].type, '?');

  // Replayed, the refused events count as bad, as they did live.
  ControlRouter router(m.params);
  for (const LoggedEvent& e : events)
    if (e.kind == LoggedKind::device) router.handle(e.device, e.line, 0);
  EXPECT_EQ(router.counters().bad, 4u);
}

// A live session with recorded controls, replayed by render at the times it
// presented, shows the same frames.
TEST(Replay, LiveSessionWithControlsReplaysFrameForFrame) {
  test::TempFolder dir("live-replay");
  const auto log = dir.path() / "controls.jsonl";
  app::SessionOptions live;
  live.input = "synth:index?frames=40";
  live.window = false;
  live.frames = 24;
  live.osc_port = -1;
  live.record_controls = log.string();
  std::vector<std::pair<double, capture::PixelBuffer>> presented;
  app::Controls* controls = nullptr;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.emplace_back(r.t, r.target->read_back());
        if (r.k == 5) controls->inbox().push(osc("/cubism/mosaic/rotation/raw", 30.0));
        if (r.k == 11) controls->inbox().push(osc("/cubism/mosaic/grid_x/raw", 3.0));
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), 24u);

  // The log holds each OSC message, then the change it caused, among the presented frames.
  std::ifstream in(log);
  std::string line;
  std::vector<std::string> events;
  int frame_lines = 0;
  while (std::getline(in, line)) {
    if (line.find("\"source\": \"frame\"") != std::string::npos) ++frame_lines;
    else events.push_back(line);
  }
  EXPECT_EQ(frame_lines, 24);
  ASSERT_EQ(events.size(), 4u);
  EXPECT_NE(events[0].find("\"source\": \"osc\", \"address\": \"/cubism/mosaic/rotation/raw\", \"args\": [30.0]"),
            std::string::npos) << events[0];
  EXPECT_NE(events[1].find("\"name\": \"mosaic.rotation\", \"value\": 30.0, \"cause\": "), std::string::npos)
      << events[1];

  // Render with the log replayed shows the presented times, with the same pixels.
  app::SessionOptions o;
  o.input = "synth:index?frames=40";
  o.controls_file = log.string();
  std::vector<std::pair<double, capture::PixelBuffer>> rendered;
  const app::SessionResult replay = app::run_render(o, [&](app::FrameReport& r) {
    rendered.emplace_back(r.t, r.target->read_back());
  });
  ASSERT_EQ(replay.exit_code, 0) << replay.error;
  ASSERT_EQ(rendered.size(), presented.size());
  for (std::size_t k = 0; k < rendered.size(); ++k) {
    EXPECT_EQ(rendered[k].first, presented[k].first) << "frame " << k;
    EXPECT_TRUE(std::isinf(test::psnr(rendered[k].second, presented[k].second))) << "frame " << k;
  }
}

// Layer b's style switch, asked for over OSC, is logged when it shows, as an
// action line naming it "b.NAME"; render of the recorded show switches layer
// b at that very frame (a recorded log switches only at its action lines,
// so before layer b's were logged its render never switched layer b).
TEST(Replay, LayerBsStyleSwitchIsLoggedWhenItShowsAndReplayedThere) {
  test::TempFolder dir("live-replay-b");
  const auto log = dir.path() / "controls.jsonl";
  app::SessionOptions live;
  live.input = "synth:index?frames=60";
  live.style_b = "timeslice";
  live.window = false;
  live.frames = 30;
  live.osc_port = -1;
  live.sets = {"mix.switch_time=0", "mix.crossfade=1"};  // a cut, and layer b all that is shown
  live.record_controls = log.string();
  std::vector<std::pair<double, capture::PixelBuffer>> presented;
  app::Controls* controls = nullptr;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.emplace_back(r.t, r.target->read_back());
        if (r.k == 5) {
          DeviceEvent e;
          e.kind = DeviceKind::osc;
          e.address.assign("/cubism/b/style");
          e.arguments[0].type = 's';
          e.arguments[0].text.assign("mosaic");
          e.argument_count = 1;
          controls->inbox().push(e);
        }
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), 30u);

  std::ifstream in(log);
  std::string line;
  int shown_lines = 0;
  while (std::getline(in, line))
    if (line.find("\"source\": \"action\", \"action\": \"style\", ") != std::string::npos &&
        line.find("\"target\": \"b.mosaic\"") != std::string::npos)  // after the frame it caught up from ("value")
      ++shown_lines;
  EXPECT_EQ(shown_lines, 1) << "layer b's switch is logged once, when it shows";

  app::SessionOptions o;
  o.input = live.input;
  o.style_b = live.style_b;
  o.sets = live.sets;
  o.controls_file = log.string();
  std::vector<std::pair<double, capture::PixelBuffer>> rendered;
  const app::SessionResult replay = app::run_render(o, [&](app::FrameReport& r) {
    rendered.emplace_back(r.t, r.target->read_back());
  });
  ASSERT_EQ(replay.exit_code, 0) << replay.error;
  ASSERT_EQ(rendered.size(), presented.size());
  for (std::size_t k = 0; k < rendered.size(); ++k) {
    EXPECT_EQ(rendered[k].first, presented[k].first) << "frame " << k;
    EXPECT_TRUE(std::isinf(test::psnr(rendered[k].second, presented[k].second))) << "frame " << k;
  }
}

// The whole performance: live from a (paced) source, its frames recorded
// losslessly and its controls logged, then `render` of the recording with
// the log gives every presented frame again, pixel for pixel.
TEST(Replay, ARecordedPerformanceRendersAsItWasPresented) {
  test::TempFolder dir("performance");
  const auto log = dir.path() / "controls.jsonl";
  const auto video = dir.path() / "input.mkv";
  write_file(dir.path() / "presets" / "calm.toml",
             "style = \"mosaic\"\nfade = 0.2\n[params]\n\"mosaic.zoom\" = 1.4\n\"mosaic.rotation.var\" = 8.0\n");
  app::SessionOptions live;
  live.input = "synth:ball";
  live.window = false;
  live.frames = 40;
  live.osc_port = -1;
  live.presets_folder = (dir.path() / "presets").string();
  live.record_controls = log.string();
  live.record_input = video.string();
  std::vector<capture::PixelBuffer> presented;
  app::Controls* controls = nullptr;
  const app::SessionResult result = app::run_live(
      live,
      [&](app::FrameReport& r) {
        presented.push_back(r.target->read_back());
        if (r.k == 5) controls->inbox().push(osc("/cubism/mosaic/rotation/raw", 30.0));
        if (r.k == 9) controls->act(ActionKind::preset, -1.0, "calm");  // a crossfade over live frames
        if (r.k == 20) controls->inbox().push(osc("/cubism/mosaic/zoom/raw", 1.1));
      },
      [&](app::Controls& c) { controls = &c; });
  ASSERT_EQ(result.exit_code, 0) << result.error;
  ASSERT_EQ(presented.size(), 40u);
  EXPECT_GT(result.stats.recorded_frames, 40);
  EXPECT_EQ(result.stats.recording_dropped, 0);
  ASSERT_TRUE(std::filesystem::exists(video));

  app::SessionOptions o;
  o.input = video.string();
  o.controls_file = log.string();
  o.presets_folder = (dir.path() / "presets").string();
  std::vector<capture::PixelBuffer> rendered;
  const app::SessionResult replay = app::run_render(o, [&](app::FrameReport& r) {
    rendered.push_back(r.target->read_back());
  });
  ASSERT_EQ(replay.exit_code, 0) << replay.error;
  ASSERT_EQ(rendered.size(), presented.size());
  for (std::size_t k = 0; k < rendered.size(); ++k)
    EXPECT_TRUE(std::isinf(test::psnr(rendered[k], presented[k]))) << "frame " << k;
  EXPECT_FALSE(std::isinf(test::psnr(presented[4], presented[30]))) << "the controls changed the picture";
}

// ---- OSC over loopback UDP

TEST(OscServer, ReceivesOverLoopbackAndCountsMalformedDatagrams) {
  ControlInbox inbox;
  OscServer server(inbox);
  ASSERT_EQ(server.start("127.0.0.1", 0), "");
  ASSERT_GT(server.port(), 0);
  lo_address to = lo_address_new("127.0.0.1", std::to_string(server.port()).c_str());
  lo_send(to, "/cubism/mosaic/zoom", "f", 0.5f);
  lo_send(to, "/cubism/b/mosaic/zoom/raw", "d", 2.0);
  lo_send(to, "/cubism/style", "s", "mosaic");
  lo_send(to, "/cubism/tap", "");
  lo_bundle bundle = lo_bundle_new(LO_TT_IMMEDIATE);
  lo_message inner = lo_message_new();
  lo_message_add_int32(inner, 1);
  lo_bundle_add_message(bundle, "/cubism/freeze", inner);
  lo_send_bundle(to, bundle);
  lo_bundle_free_recursive(bundle);
  lo_address_free(to);
  {
    // A datagram that is not OSC, through a plain UDP socket.
    const int sock = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in where{};
    where.sin_family = AF_INET;
    where.sin_port = htons(static_cast<std::uint16_t>(server.port()));
    inet_pton(AF_INET, "127.0.0.1", &where.sin_addr);
    const char garbage[] = "this is not OSC at all";
    ::sendto(sock, garbage, sizeof garbage, 0, reinterpret_cast<sockaddr*>(&where), sizeof where);
    ::close(sock);
  }

  std::vector<DeviceEvent> events;
  for (int i = 0; i < 200 && events.size() < 5; ++i) {
    std::vector<DeviceEvent> more;
    inbox.drain(more);
    events.insert(events.end(), more.begin(), more.end());
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(events.size(), 5u);
  EXPECT_EQ(events[0].address, "/cubism/mosaic/zoom");
  EXPECT_EQ(events[0].arguments[0].type, 'f');
  EXPECT_NEAR(events[0].arguments[0].number, 0.5, 1e-7);
  EXPECT_EQ(events[1].address, "/cubism/b/mosaic/zoom/raw");
  EXPECT_EQ(events[2].arguments[0].text, "mosaic");
  EXPECT_EQ(events[3].argument_count, 0);
  EXPECT_EQ(events[4].address, "/cubism/freeze");
  EXPECT_EQ(events[0].device, "127.0.0.1");
  for (int i = 0; i < 100 && server.malformed() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(server.malformed(), 1u);

  // Through the router: each address form.
  MosaicParams m;
  ControlRouter router(m.params);
  for (const DeviceEvent& e : events) router.handle(e, -1, 0);
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  router.apply(0, applied, actions);
  EXPECT_NEAR(m.params.value(m.id("mosaic.zoom")), m.params.from_unit(m.id("mosaic.zoom"), 0.5), 1e-6);
  EXPECT_EQ(actions.size(), 3u);  // style, tap, freeze
  EXPECT_EQ(router.counters().bad, 1u) << "layer b does not exist yet";
}

// liblo's argument pointers step by 4 bytes, so a double or int64 after a
// string sits misaligned: values are copied out by bytes. A NaN, an infinity
// or an integer beyond 2^53 becomes a refused argument, counted.
TEST(OscServer, ValuesAreReadWhereverTheySitAndUnusableOnesAreRefused) {
  ControlInbox inbox;
  OscServer server(inbox);
  auto send = [&](lo_message message, const char* address) {
    std::vector<std::uint8_t> bytes(lo_message_length(message, address) + 1);  // +1: misalign the whole datagram too
    std::size_t size = 0;
    lo_message_serialise(message, address, bytes.data() + 1, &size);
    lo_message_free(message);
    server.receive({bytes.data() + 1, size}, "127.0.0.1");
  };
  lo_message good = lo_message_new();
  lo_message_add_string(good, "ab");
  lo_message_add_double(good, 0.25);
  lo_message_add_int64(good, -(std::int64_t{1} << 40));
  lo_message_add_float(good, 0.5f);
  send(good, "/cubism/mosaic/zoom");
  lo_message bad = lo_message_new();
  lo_message_add_float(bad, std::nanf(""));
  lo_message_add_double(bad, -INFINITY);
  lo_message_add_int64(bad, std::int64_t{1} << 60);
  lo_message_add_int32(bad, INT32_MIN);
  send(bad, "/cubism/mosaic/zoom");

  std::vector<DeviceEvent> events;
  inbox.drain(events);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].arguments[0].text, "ab");
  EXPECT_EQ(events[0].arguments[1].number, 0.25);
  EXPECT_EQ(events[0].arguments[2].number, -1099511627776.0);
  EXPECT_EQ(events[0].arguments[3].number, 0.5);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(events[1].arguments[i].type, '?') << "argument " << i;
  EXPECT_EQ(events[1].arguments[3].number, INT32_MIN);
  EXPECT_EQ(server.bad_values(), 3u);

  MosaicParams m;
  ControlRouter router(m.params);
  const double before = m.params.value(m.id("mosaic.zoom"));
  router.handle(events[1], -1, 0);
  std::vector<AppliedChange> applied;
  std::vector<Action> actions;
  router.apply(0, applied, actions);
  EXPECT_EQ(router.counters().bad, 1u);
  EXPECT_EQ(m.params.value(m.id("mosaic.zoom")), before);
}

TEST(OscServer, ABusyPortOrBadAddressIsOneLine) {
  ControlInbox inbox;
  OscServer first(inbox);
  ASSERT_EQ(first.start("127.0.0.1", 0), "");
  OscServer second(inbox);
  const std::string error = second.start("127.0.0.1", first.port());
  EXPECT_NE(error.find("cannot listen on 127.0.0.1:" + std::to_string(first.port())), std::string::npos) << error;
  EXPECT_EQ(OscServer(inbox).start("localhost.example", 0), "--osc-bind localhost.example: not an IPv4 address");
}

}  // namespace
}  // namespace cubism
