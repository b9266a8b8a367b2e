// The performer's side of `live`. See live_desk.hpp.
#include "app/live_desk.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <imgui.h>

#include "controllers/keyboard.hpp"
#include "live/edge_snap.hpp"
#include "live/shard_set.hpp"
#include "app/output_mapping.hpp"
#include "render/mapping_editor_overlay.hpp"
#include "live/style.hpp"

static_assert(cubism::render::kTransportCues == cubism::capture::ClipTransport::kCues, "the panel offers every cue point");
static_assert(cubism::controllers::key_shift == cubism::render::WindowContext::shift_bit, "the window and the key table mark shift alike");

namespace cubism::app {

std::optional<double> LiveTime::next(std::int64_t newest, double elapsed_seconds, std::int64_t last) {
  if (seek_to_) frozen_ = true;
  if (std::exchange(play_on_, false)) frozen_ = false;
  clock_.set_frozen(frozen_);
  if (seek_to_) clock_.seek(*std::exchange(seek_to_, std::nullopt));
  const std::optional<double> t = clock_.next(newest, elapsed_seconds, last);
  if (t)
    timeline_ = {*t, clock_.earliest(newest), last >= 0 ? static_cast<double>(last) : clock_.latest(newest), frozen_};
  return t;
}

LiveDesk::LiveDesk(Scene& scene, LiveTime& time, render::WindowContext* window, render::WindowOutput* window_output,
                   const SessionOptions& options)
    : scene_(scene),
      controls_(scene.controls()),
      time_(time),
      window_(window),
      window_output_(window_output),
      options_(options),
      key_hints_(controllers::describe_key_bindings()) {
  messages_.reserve(8);
  for (const live::StyleEntry& entry : live::style_catalog()) style_names_.push_back(entry.name);
  if (!window_output_) return;
  Prepared& p = scene.prepared();
  panel_ = std::make_unique<render::ControlPanel>(p.params);
  panel_->set_time_controls(p.time_controls, p.past, p.lookahead);
  panel_->set_visible(options.panel);
  panel_requests_.changes.reserve(64);
  const live::ShardSetEditing* editable = nullptr;
  for (const auto& style : p.styles)
    if (const live::ShardSetEditing* editing = style->editing(); editing && !editable) editable = editing;
  if (editable) {
    shard_editor_ = std::make_unique<render::ShardEditor>(
        editable->shards(),
        options.shards_file.empty() ? std::filesystem::path("shards.json") : std::filesystem::path(options.shards_file));
    // Snap to edge: the strongest edge near a line in the frame shown now.
    shard_editor_->set_edge_snapper([this](const live::LineKey& line) -> std::optional<live::LineKey> {
      const capture::Frame frame = scene_.engine().cube().frame(static_cast<std::int64_t>(std::llround(shown_t_)));
      if (!frame.valid()) return std::nullopt;
      return live::snap_to_edge(*frame.pixels, line);
    });
  }
  window_output_->set_overlay([this] { draw_overlay(); });
}

Failure LiveDesk::open_control_screen(const render::ControlScreen& screen) {
  if (!screen.note.empty()) live::log_warning(screen.note);
  if (screen.kind == render::ControlScreen::Kind::overlay || !window_ || !panel_) return {};
  std::string error;
  bool bad_input = false;
  performer_ = render::PerformerScreen::open(screen, *window_, error, bad_input);
  if (!performer_) return Failure::of(bad_input ? FailureKind::bad_input : FailureKind::failed, error);
  scene_.mixer().draw_layers_apart(true);  // layer a's preview while b shows
  window_output_->set_overlay({});  // the output shows the picture only
  window_output_->set_messages({});
  // The shard editor over the shown preview: its mouse there, mapped onto the picture.
  view_.over_shown = [this](const render::ShownPreview& shown) {
    if (!shown.has_picture) return;
    draw_shard_editor({shown.x, shown.y, shown.width, shown.height},
                      {shown.draw_list, shown.hovered, shown.free_x, shown.free_y});
  };
  live::log_info(screen.kind == render::ControlScreen::Kind::window
                     ? std::string("the performer's screen in a window beside the output")
                     : "the performer's screen on monitor " + screen.monitor);
  return {};
}

bool LiveDesk::poll() {
  if (!window_) return true;
  window_->poll();
  for (int key : window_->keys_pressed()) press(key);
  if (window_->should_close()) quit_ = true;
  if (performer_) {
    performer_->window().poll();
    for (int key : performer_->window().keys_pressed()) press(key);
    if (performer_->window().should_close()) close_control_screen("was closed");
    else if (performer_->window().monitor_lost()) close_control_screen("lost its monitor (unplugged)");
  }
  take_panel_requests();
  // Fullscreen, the cursor shows only while there is something to point at.
  window_->want_cursor(!performer_ && ((panel_ && panel_->visible()) || (shard_editor_ && shard_editor_->visible()) ||
                                       (mapping_editor_ && mapping_editor_->visible())));
  if (performer_) draw_performer_screen();
  return !quit_;
}

// The pictures of the last frame drawn (still in their textures), the
// panel with what it asked for taken at the next poll.
void LiveDesk::draw_performer_screen() {
  view_.previews = previews();
  view_.messages = messages_;
  view_.audio = figures_.audio;
  live::copy_recent_log(recent_log_);
  view_.log = &recent_log_;
  performer_->draw(view_, *panel_, scene_.prepared().params, panel_status_, panel_requests_);
}

// The output never stops for it: its window, its outputs and its frame loop
// do not depend on the performer's screen, which is only drawn from poll().
void LiveDesk::close_control_screen(const char* why) {
  performer_.reset();  // its window and its Dear ImGui go; the output's context is current again
  view_.over_shown = nullptr;
  scene_.mixer().draw_layers_apart(false);  // no layer previews to draw apart for
  if (!window_->start_gui()) {
    live::log_error(std::string("the performer's screen ") + why +
                    "; the panel cannot come back over the picture (the show goes on without it)");
    return;
  }
  window_output_->set_overlay([this] { draw_overlay(); });
  window_output_->set_messages(messages_);
  live::log_warning(std::string("the performer's screen ") + why +
                    ": the panel is over the picture now (Tab hides it); the show goes on");
}

// The layers' pictures are those of the scene shown (an input bank's shown
// input); layer b's own input, where it has one, is layer b.
std::array<render::Preview, 4> LiveDesk::previews() const {
  std::array<render::Preview, 4> previews;
  const Scene& layers = layers_ ? *layers_ : scene_;
  const Mixer& mixer = layers.mixer();
  const render::RenderTarget* shown = shown_picture_ ? shown_picture_ : layers.picture_if_attached();
  const render::RenderTarget* a = mixer.layer_picture(0);
  const render::RenderTarget* b = b_input_ ? b_input_ : mixer.layer_picture(1);
  previews[0] = {shown, "shown", ""};
  if (a) previews[1] = {a, "layer a", ""};
  else if (b_input_) previews[1] = {nullptr, "layer a", "drawn into the output, b's input laid over it"};
  else if (!b && shown == layers.picture_if_attached()) previews[1] = {shown, "layer a (all that is shown)", ""};
  else if (!b) previews[1] = {layers.picture_if_attached(), "layer a (all its input shows)", ""};
  else previews[1] = {nullptr, "layer a", "drawn into the output, b laid over it"};
  previews[2] = {b, b_input_ ? "layer b (its own input)" : "layer b",
                 layers.prepared().has_b ? "not drawn: the crossfader is at a" : "no layer b (--style-b)"};
  previews[3] = {cued_, "cued", "nothing cued"};
  return previews;
}

void LiveDesk::press(int key) {
  const controllers::KeyPress press = controllers::action_for_key(key);
  switch (press.action) {
    case controllers::KeyAction::quit: quit_ = true; break;
    case controllers::KeyAction::toggle_freeze: controls_.act(controllers::ActionKind::freeze); break;
    case controllers::KeyAction::toggle_panel: if (panel_) panel_->toggle_visible(); break;
    case controllers::KeyAction::toggle_editor: if (shard_editor_) shard_editor_->toggle_visible(); break;
    case controllers::KeyAction::toggle_mapping_editor:
      if (mapping_editor_) mapping_editor_->toggle_visible();
      else live::log_warning("M: no mapping to edit (live --mapping FILE; an empty FILE is the identity)");
      break;
    case controllers::KeyAction::step_back: time_.step(-1.0); break;
    case controllers::KeyAction::snapshot: snapshot_requested_ = true; break;
    case controllers::KeyAction::step_forward: time_.step(1.0); break;
    case controllers::KeyAction::toggle_fullscreen: window_->set_fullscreen(!window_->fullscreen()); break;
    case controllers::KeyAction::tap: controls_.act(controllers::ActionKind::tap); break;
    case controllers::KeyAction::reseed:
    case controllers::KeyAction::reseed_b:
      controls_.act(controllers::ActionKind::reseed, -1.0, press.action == controllers::KeyAction::reseed ? "" : "b");
      break;
    case controllers::KeyAction::next_style: controls_.act(controllers::ActionKind::style, -1.0, ""); break;
    case controllers::KeyAction::recall_preset: {
      char name[8];
      std::snprintf(name, sizeof name, "#%d", press.index);
      controls_.act(controllers::ActionKind::preset, -1.0, name);
      break;
    }
    case controllers::KeyAction::take_input:
    case controllers::KeyAction::cue_input: {
      // As OSC's /cubism/input N and /cubism/cue N: through the one door, logged.
      char index[12];
      std::snprintf(index, sizeof index, "%d", press.index - 1);
      controls_.act(press.action == controllers::KeyAction::take_input ? controllers::ActionKind::input
                                                                       : controllers::ActionKind::cue,
                    -1.0, index);
      break;
    }
    case controllers::KeyAction::none: break;
  }
}

// What the panel asked for last frame, through the one door.
void LiveDesk::take_panel_requests() {
  if (panel_requests_.empty()) return;
  for (const auto& [id, value] : panel_requests_.changes) controls_.change(id, value);
  if (panel_requests_.learn) controls_.router().learn(*panel_requests_.learn);
  if (panel_requests_.cancel_learn) controls_.router().cancel_learn();
  if (panel_requests_.style) controls_.act(controllers::ActionKind::style, -1.0, style_names_[*panel_requests_.style]);
  if (panel_requests_.preset && *panel_requests_.preset < controls_.presets().names().size())
    controls_.act(controllers::ActionKind::preset, panel_requests_.preset_fade_seconds,
                  controls_.presets().names()[*panel_requests_.preset]);
  if (panel_requests_.save_preset) controls_.save_preset(std::string(*panel_requests_.save_preset));
  if (panel_requests_.lfo) {
    const auto& [id, lfo] = *panel_requests_.lfo;
    std::optional<controllers::Lfo> set;
    if (lfo) set = controllers::Lfo{static_cast<controllers::LfoShape>(lfo->shape), lfo->depth, lfo->division};
    controls_.router().set_lfo(id, set);
    panel_->show_lfo(id, lfo);
  }
  if (panel_requests_.tap) controls_.act(controllers::ActionKind::tap);
  if (panel_requests_.toggle_freeze) controls_.act(controllers::ActionKind::freeze);
  if (panel_requests_.toggle_fullscreen && window_) window_->set_fullscreen(!window_->fullscreen());
  // The transport's buttons, as OSC's /cubism/restart, /cubism/cue_point N, /cubism/jump N: logged, replayed.
  if (panel_requests_.restart) controls_.act(controllers::ActionKind::restart);
  if (const std::optional<int> cue = panel_requests_.set_cue; cue && *cue >= 0 && *cue < render::kTransportCues)
    controls_.act(controllers::ActionKind::cue_point, static_cast<double>(*cue));
  if (const std::optional<int> cue = panel_requests_.jump_cue; cue && *cue >= 0 && *cue < render::kTransportCues)
    controls_.act(controllers::ActionKind::jump, static_cast<double>(*cue));
  panel_requests_.clear();
}

// "voronoi: Cubist diamonds (N: the next style)": the name and its
// description's title (what comes before its first colon).
std::string LiveDesk::style_caption(std::size_t style) {
  const live::StyleEntry& entry = live::style_catalog()[style];
  const std::string_view title = entry.description.substr(0, entry.description.find(':'));
  std::string caption(entry.name);
  if (title.size() != entry.name.size() || !std::equal(title.begin(), title.end(), entry.name.begin(), [](char a, char b) {
        return std::tolower(static_cast<unsigned char>(a)) == std::tolower(static_cast<unsigned char>(b));
      }))
    caption.append(": ").append(title);
  return caption + " (N: the next style)";
}

void LiveDesk::update_messages(bool filling) {
  GpuTools& tools = scene_.gpu().tools;
  const bool frozen = time_.frozen();
  // --cycle-styles names the style shown (the demo); otherwise the panel does.
  const std::size_t style = options_.cycle_styles > 0.0 ? scene_.mixer().shown_style() : 0;
  if (tools.shaders.builds() == shown_builds_ && frozen == shown_frozen_ && filling == shown_filling_ &&
      style == shown_style_)
    return;
  shown_builds_ = tools.shaders.builds();
  shown_frozen_ = frozen;
  shown_filling_ = filling;
  shown_style_ = style;
  messages_.clear();
  if (options_.cycle_styles > 0.0) messages_.push_back(style_caption(style));
  for (const std::string& line : tools.shaders.errors()) messages_.push_back("shader: " + line);
  if (frozen) messages_.emplace_back("FROZEN (space releases)");
  if (filling) messages_.emplace_back("filling the look-ahead ...");
  if (window_output_ && !performer_) window_output_->set_messages(messages_);
}

void LiveDesk::showing(double t, double beats, const DeskFigures& figures) {
  shown_t_ = t;
  shown_beats_ = beats;
  figures_ = figures;
  if (panel_) fill_panel_status();
}

void LiveDesk::fill_panel_status() {
  const controllers::ControlRouter& router = controls_.router();
  const live::Engine& engine = scene_.engine();
  panel_status_.style = style_names_[engine.active_style()];
  panel_status_.style_b = scene_.prepared().has_b ? style_names_[engine.active_style(1)] : std::string_view();
  panel_status_.styles = style_names_;
  panel_status_.presets = controls_.presets().names();
  panel_status_.lookahead = figures_.lookahead;
  panel_status_.output_fps = figures_.output_fps;
  panel_status_.input_fps = scene_.prepared().info.fps;
  panel_status_.frames_in = engine.frames_in();
  panel_status_.frames_out = figures_.frames_out;
  panel_status_.dropped = engine.dropped();
  panel_status_.frozen = time_.frozen();
  panel_status_.fullscreen = window_ && window_->fullscreen();
  panel_status_.bpm = router.tempo().bpm();
  panel_status_.beats = shown_beats_;
  panel_status_.tempo_source = controllers::Tempo::display_name(router.tempo().source());
  panel_status_.learning = router.learning();
  std::size_t lines = 0;
  router.for_each_monitor_line([&](std::string_view line) { monitor_lines_[lines++] = line; });
  panel_status_.monitor = std::span<const std::string_view>(monitor_lines_.data(), lines);
  const controllers::ControlCounters& c = router.counters();
  panel_status_.midi_events = c.midi;
  panel_status_.osc_events = c.osc;
  panel_status_.hid_events = c.hid;
  panel_status_.bad_events = c.bad;
  panel_status_.coalesced = c.coalesced;
  panel_status_.preset_message = controls_.preset_message();
  panel_status_.key_hints = key_hints_;
  panel_status_.transport = scene_.prepared().transport != nullptr;
}

void LiveDesk::draw_overlay() {
  panel_->draw(scene_.prepared().params, panel_status_, panel_requests_);
  if (!shard_editor_ && !mapping_editor_) return;
  int fw = 0, fh = 0;
  window_->framebuffer_size(fw, fh);
  const render::RenderTarget& picture = scene_.picture();
  const render::Letterbox box = render::letterbox(fw, fh, picture.width(), picture.height());
  // ImGui's mouse is in window coordinates; the letterbox in framebuffer pixels.
  const ImVec2 scale = ImGui::GetIO().DisplayFramebufferScale;
  const float sx = scale.x > 0.0f ? scale.x : 1.0f, sy = scale.y > 0.0f ? scale.y : 1.0f;
  const float x = static_cast<float>(box.x) / sx, y = static_cast<float>(fh - box.y - box.height) / sy,
              width = static_cast<float>(box.width) / sx, height = static_cast<float>(box.height) / sy;
  draw_mapping_editor(x, y, width, height);
  if (shard_editor_) draw_shard_editor({x, y, width, height}, {});
}

void LiveDesk::edit_mapping(OutputMapping& mapping) {
  if (!window_output_ || !mapping.current()) return;
  mapping_ = &mapping;
  mapping_editor_ = std::make_unique<render::MappingEditor>(*mapping.current(), mapping.file(), mapping.width(),
                                                            mapping.height());
}

// M: the mapping's handles over the picture (the outputs' picture: the
// mapped one); each change goes to the pass at once, a file read again
// (an edit elsewhere) to the editor.
void LiveDesk::draw_mapping_editor(float x, float y, float width, float height) {
  if (!mapping_editor_) return;
  if (mapping_->take_reloaded()) mapping_editor_->replace(*mapping_->current());
  render::draw_mapping_editor(*mapping_editor_, {x, y, width, height});
  if (mapping_editor_->take_changed()) mapping_->set(mapping_editor_->mapping());
}

// While a style that offers a shard set to edit shows; its edits go to that
// style on both layers.
void LiveDesk::draw_shard_editor(const render::ShardEditor::Area& area, const render::ShardEditor::Canvas& canvas) {
  if (!shard_editor_) return;
  const std::size_t style = scene_.engine().active_style();
  live::ShardSetEditing* shown = scene_.prepared().styles[style]->editing();
  if (!shown) return;
  live::ShardSetEditing& editing = *shown;
  shard_editor_->draw(editing.shards().local_time(shown_t_, scene_.prepared().info.fps, shown_beats_), area,
                      time_.timeline(), canvas);
  if (shard_editor_->take_changed()) {
    editing.set_shards(shard_editor_->set());
    const auto& layer_b = scene_.prepared().styles_b;  // the same style of layer b gets the same edits
    if (style < layer_b.size())
      if (live::ShardSetEditing* b = layer_b[style]->editing()) b->set_shards(shard_editor_->set());
  }
  if (const std::optional<double> seek = shard_editor_->take_seek()) time_.seek(*seek);
  if (shard_editor_->take_play()) time_.play_on();
}

}  // namespace cubism::app
