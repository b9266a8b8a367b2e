#include "controllers/keyboard.hpp"

#include <array>

namespace cubism::controllers {

namespace {

constexpr std::array bindings{
    KeyBinding{' ', ' ', "space", KeyAction::toggle_freeze, "freeze / release to live time"},
    KeyBinding{'F', 'F', "F", KeyAction::toggle_freeze, "freeze / release to live time"},
    KeyBinding{key_tab, key_tab, "Tab", KeyAction::toggle_panel, "show / hide the panel"},
    KeyBinding{key_f11, key_f11, "F11", KeyAction::toggle_fullscreen, "fullscreen / window"},
    KeyBinding{'T', 'T', "T", KeyAction::tap, "tap tempo"},
    KeyBinding{'N', 'N', "N", KeyAction::next_style, "next style"},
    KeyBinding{'E', 'E', "E", KeyAction::toggle_editor, "show / hide the shard editor (shards style)"},
    KeyBinding{'M', 'M', "M", KeyAction::toggle_mapping_editor, "show / hide the mapping editor (--mapping)"},
    KeyBinding{',', ',', ",", KeyAction::step_back, "step a frame back (frozen)"},
    KeyBinding{'.', '.', ".", KeyAction::step_forward, "step a frame on (frozen)"},
    KeyBinding{'P', 'P', "P", KeyAction::snapshot, "save the picture as a PNG (cubism-snapshot-*.png)"},
    KeyBinding{'R', 'R', "R", KeyAction::reseed, "a new seed for the style's random choices"},
    KeyBinding{key_shift | 'R', key_shift | 'R', "shift+R", KeyAction::reseed_b, "a new seed for layer b's style"},
    KeyBinding{'1', '9', "1..9", KeyAction::recall_preset, "recall the n-th preset"},
    // Not the digits (the presets'): F1..F9 take the bank's inputs 0..8.
    KeyBinding{key_f1, key_f9, "F1..F9", KeyAction::take_input, "take input 0..8 (--input, --deck)"},
    KeyBinding{key_shift | key_f1, key_shift | key_f9, "shift+F1..F9", KeyAction::cue_input, "cue input 0..8"},
    KeyBinding{key_escape, key_escape, "Escape", KeyAction::quit, "quit"},
    KeyBinding{'Q', 'Q', "Q", KeyAction::quit, "quit"},
};

}  // namespace

std::span<const KeyBinding> default_key_bindings() { return bindings; }

KeyPress action_for_key(int key) {
  for (const KeyBinding& binding : bindings)
    if (key >= binding.key && key <= binding.last_key) return {binding.action, key - binding.key + 1};
  if (key & key_shift) return action_for_key(key & ~key_shift);  // shift+Q quits as Q does
  return {};
}

std::string describe_key_bindings() {
  // Consecutive bindings with one description share a line: "space, F: freeze ...".
  std::string text;
  for (std::size_t i = 0; i < bindings.size(); ++i) {
    const bool continues_previous = i > 0 && bindings[i].action == bindings[i - 1].action;
    if (continues_previous) {
      text += ", ";
    } else if (i > 0) {
      text += "; ";
    }
    text += bindings[i].key_name;
    const bool last_of_group = i + 1 == bindings.size() || bindings[i + 1].action != bindings[i].action;
    if (last_of_group) {
      text += ": ";
      text += bindings[i].description;
    }
  }
  return text;
}

}  // namespace cubism::controllers
