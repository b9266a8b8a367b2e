#pragma once
// Keyboard bindings of the live window: which key does what. Bindings are
// data (a table), so the help text, the on-screen hints and the frame loop
// all read the same list.
//
// Key codes are GLFW's: a printable key is its upper-case ASCII code
// ('F', ' '), the others are GLFW_KEY_* values. This layer includes no GLFW
// header; the window hands its codes over as plain ints.
#include <span>
#include <string>

namespace cubism::controllers {

enum class KeyAction {
  none,
  quit,               // leave live
  toggle_freeze,      // hold the output time while the cube fills; again: release to live time
  toggle_panel,       // show / hide the control panel
  toggle_fullscreen,
  tap,                // tap tempo
  next_style,
  recall_preset,      // the n-th preset of the active style (n from the key)
  toggle_editor,      // show / hide the shard editor (shards style)
  toggle_mapping_editor,  // show / hide the output mapping's editor (--mapping)
  step_back,          // freeze one frame earlier (within what the ring holds)
  step_forward,       // freeze one frame later (no later than live)
  snapshot,           // the picture as a PNG
  take_input,         // the input bank: input n-1 shows (n from the key; through Controls::act, logged)
  cue_input,          // the input bank: input n-1 is cued (previewed on the performer's screen)
  reseed,             // a new seed for the active style's random choices (through Controls::act, logged)
  reseed_b,           // the same for layer b's style
};

struct KeyBinding {
  int key;
  int last_key;          // a range of keys (1..9); == key for one
  const char* key_name;  // as the help text prints it
  KeyAction action;
  const char* description;
};

struct KeyPress {
  KeyAction action = KeyAction::none;
  int index = 0;  // recall_preset, take_input, cue_input: 1 for the first
};

// Named GLFW key codes this table uses.
inline constexpr int key_escape = 256;
inline constexpr int key_tab = 258;
inline constexpr int key_f1 = 290;
inline constexpr int key_f9 = 298;
inline constexpr int key_f11 = 300;
// The window marks a key pressed with shift held by this bit
// (render::WindowContext::shift_bit); a binding of key | key_shift wants
// shift, the others take the key with or without it.
inline constexpr int key_shift = 1 << 16;

// The default bindings, in the order the help text lists them.
std::span<const KeyBinding> default_key_bindings();

// The action bound to `key` (with key_shift: the shifted binding, else the
// key's own), or KeyAction::none.
KeyPress action_for_key(int key);

// "space, F: freeze / release; Escape, Q: quit" for --help and the overlay.
std::string describe_key_bindings();

}  // namespace cubism::controllers
