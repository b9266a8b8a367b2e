// The performer's panel: see control_panel.hpp.
#include "render/control_panel.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include "render/gui_layer.hpp"
#include "render/render_target.hpp"

namespace cubism::render {
namespace {

constexpr float kNameWidth = 104.0f;
constexpr float kVarianceWidth = 78.0f;
constexpr float kPanelWidth = 400.0f;

constexpr const char* kLfoShapes[] = {"sine", "triangle", "square", "saw"};
constexpr double kLfoDivisions[] = {0.25, 0.5, 1.0, 2.0, 4.0, 8.0};
constexpr const char* kLfoDivisionNames[] = {"1/16", "1/8", "1/4 (beat)", "1/2", "bar", "2 bars"};

// "mosaic" of "mosaic.zoom"; the whole name when it has no dot.
// Layer b's controls ("b.style.param") are sections of their own ("b.style").
std::size_t section_end(std::string_view name) {
  const std::size_t from = name.substr(0, 2) == "b." ? 2 : 0;
  return name.find('.', from);
}

std::string_view section_of(std::string_view name) {
  const std::size_t dot = section_end(name);
  return dot == std::string_view::npos ? name : name.substr(0, dot);
}

std::string_view short_name(std::string_view name) {
  const std::size_t dot = section_end(name);
  return dot == std::string_view::npos ? name : name.substr(dot + 1);
}

// The travel a parameter's slider offers, in its own units.
std::pair<double, double> slider_range(const live::ParamSpec& spec) { return {spec.usable_min, spec.usable_max}; }

// Whether a section shows on a performer's screen: a style's only while it is active on its layer.
bool shown_docked(std::string_view title, const PanelStatus& status) {
  const bool layer_b = title.substr(0, 2) == "b.";
  const std::string_view name = layer_b ? title.substr(2) : title;
  if (std::find(status.styles.begin(), status.styles.end(), name) == status.styles.end()) return true;  // shared
  return layer_b ? name == status.style_b : name == status.style;
}

std::string format_for(const live::ParamSpec& spec) {
  std::string format = spec.type == live::ParamType::real ? "%.3g" : "%d";
  if (!spec.unit.empty()) {
    std::string unit;
    for (char c : spec.unit) unit += c == '%' ? std::string("%%") : std::string(1, c);
    format += " " + unit;
  }
  return format;
}

const ImVec4 kBeyondColour(0.85f, 0.45f, 0.1f, 1.0f);  // as the learn button's waiting colour

}  // namespace

RingReach ring_reach(const live::TimeControl& control, double value, int past, int lookahead) {
  RingReach reach;
  const double k = control.frames_per_unit;
  if (!(std::isfinite(k) && k > 0.0) || !std::isfinite(value)) return reach;
  const double back = std::max(0, past), ahead = std::max(0, lookahead);
  double frames = 0.0, keeps = back;
  switch (control.reach) {
    case live::TimeControl::Reach::offset:
      frames = std::abs(value * k);
      reach.back = value < 0.0;
      keeps = reach.back ? back : ahead;
      break;
    case live::TimeControl::Reach::inverse_back:
      if (!(value > 0.0)) return reach;
      frames = k / value;
      break;
    case live::TimeControl::Reach::window:  // both ways: the nearer end of the cube bounds it
      frames = std::max(0.0, value * k + control.beyond);
      reach.back = back <= ahead;
      keeps = std::min(back, ahead);
      break;
    case live::TimeControl::Reach::ahead:
      frames = std::max(0.0, value * k + control.beyond);
      reach.back = false;
      keeps = ahead;
      break;
  }
  // The usable range's ends reach the cube's ends exactly, up to rounding.
  reach.beyond = frames > keeps + 1e-6 * std::max(1.0, keeps);
  reach.frames = static_cast<int>(std::min(1e9, std::ceil(frames - 1e-9)));
  reach.keeps = static_cast<int>(keeps);
  return reach;
}

void PanelRequests::clear() {
  changes.clear();
  learn.reset();
  cancel_learn = false;
  style.reset();
  preset.reset();
  save_preset.reset();
  lfo.reset();
  tap = toggle_freeze = toggle_fullscreen = false;
  restart = false;
  set_cue.reset();
  jump_cue.reset();
}

bool PanelRequests::empty() const {
  return changes.empty() && !learn && !cancel_learn && !style && !preset && !save_preset && !lfo && !tap &&
         !toggle_freeze && !toggle_fullscreen && !restart && !set_cue && !jump_cue;
}

std::span<const char* const> lfo_shape_names() { return kLfoShapes; }

void draw_messages(std::span<const std::string> lines) {
  ImGui::SetNextWindowPos(ImVec2(12, 12));
  ImGui::SetNextWindowBgAlpha(0.75f);
  ImGui::Begin("messages", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoInputs |
                   ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing);
  for (const std::string& line : lines) ImGui::TextUnformatted(line.c_str());
  ImGui::End();
}

ControlPanel::ControlPanel(const live::ParamSet& params) {
  const std::size_t n = params.size();
  formats_.reserve(n);
  rects_.assign(n, {});
  learn_rects_.assign(n, {});
  lfos_.assign(n, std::nullopt);
  lfo_edits_.assign(n, PanelLfo{});
  reach_.assign(n, ReachMark{});
  for (live::ParamId id = 0; id < static_cast<live::ParamId>(n); ++id) {
    const live::ParamSpec& spec = params.spec(id);
    formats_.push_back(format_for(spec));
    if (spec.variance_of >= 0) continue;  // drawn beside its mean
    const std::string_view section = section_of(spec.name);
    auto found = std::find_if(sections_.begin(), sections_.end(),
                              [&](const Section& s) { return s.title == section; });
    if (found == sections_.end()) {
      sections_.push_back({std::string(section), {}});
      found = sections_.end() - 1;
    }
    found->means.push_back(id);
  }
}

void ControlPanel::set_time_controls(std::span<const live::TimeControl> controls, int past, int lookahead) {
  past_ = past;
  lookahead_ = lookahead;
  for (ReachMark& mark : reach_) mark = ReachMark{};
  for (const live::TimeControl& control : controls) {
    if (control.id < 0 || static_cast<std::size_t>(control.id) >= reach_.size()) continue;
    ReachMark& mark = reach_[static_cast<std::size_t>(control.id)];
    mark.timed = true;
    mark.control = control;
  }
}

std::string_view ControlPanel::reach_note(live::ParamId id) const {
  const ReachMark& mark = reach_[static_cast<std::size_t>(id)];
  return mark.beyond ? std::string_view(mark.note.data()) : std::string_view();
}

void ControlPanel::refresh_reach(const live::ParamSet& params) {
  for (std::size_t i = 0; i < reach_.size(); ++i) {
    ReachMark& mark = reach_[i];
    if (!mark.timed) continue;
    const auto id = static_cast<live::ParamId>(i);
    const double asked = params.asked(id);
    if (mark.made && asked == mark.asked) continue;
    mark.made = true;
    mark.asked = asked;
    const RingReach reach = ring_reach(mark.control, asked, past_, lookahead_);
    // Marked where the value was held for it (a range wholly beyond a tiny cube keeps its nearest end unmarked).
    mark.beyond = reach.beyond && asked != params.value(id);
    if (!reach.beyond) continue;
    char value[48];
    // (The slider's own format, with its unit: "%.3g s", "%d".)
    if (params.spec(id).type == live::ParamType::real) std::snprintf(value, sizeof value, formats_[i].c_str(), asked);
    else std::snprintf(value, sizeof value, formats_[i].c_str(), static_cast<int>(std::lround(asked)));
    std::snprintf(mark.note.data(), mark.note.size(), reach.back ? "%s reaches %d frames back; the cube keeps %d"
                                                                  : "%s reaches %d frames ahead; the look-ahead is %d",
                  value, reach.frames, reach.keeps);
  }
}

void ControlPanel::show_lfo(live::ParamId id, std::optional<PanelLfo> lfo) {
  lfos_[static_cast<std::size_t>(id)] = lfo;
  if (lfo) lfo_edits_[static_cast<std::size_t>(id)] = *lfo;
}

void ControlPanel::draw_slider(const live::ParamSet& params, live::ParamId id, float width,
                               PanelRequests& requests) {
  const live::ParamSpec& spec = params.spec(id);
  const double current = params.value(id);
  const char* format = formats_[static_cast<std::size_t>(id)].c_str();
  ImGui::PushID(id);
  ImGui::SetNextItemWidth(width);
  switch (spec.type) {
    case live::ParamType::real: {
      const auto [low, high] = slider_range(spec);
      float value = static_cast<float>(current);
      ImGuiSliderFlags flags = ImGuiSliderFlags_AlwaysClamp;
      if (spec.curve == live::Curve::exponential && low > 0.0) flags |= ImGuiSliderFlags_Logarithmic;
      if (ImGui::SliderFloat("##value", &value, static_cast<float>(low), static_cast<float>(high), format, flags))
        requests.changes.emplace_back(id, static_cast<double>(value));
      break;
    }
    case live::ParamType::integer: {
      const auto [low, high] = slider_range(spec);
      int value = static_cast<int>(current);
      if (ImGui::SliderInt("##value", &value, static_cast<int>(low), static_cast<int>(high), format,
                           ImGuiSliderFlags_AlwaysClamp))
        requests.changes.emplace_back(id, static_cast<double>(value));
      break;
    }
    case live::ParamType::boolean: {
      bool value = current != 0.0;
      if (ImGui::Checkbox("##value", &value)) requests.changes.emplace_back(id, value ? 1.0 : 0.0);
      break;
    }
    case live::ParamType::choice: {
      const int index = static_cast<int>(current);
      const char* preview = index >= 0 && index < static_cast<int>(spec.choices.size())
                                ? spec.choices[static_cast<std::size_t>(index)].c_str()
                                : "?";
      if (ImGui::BeginCombo("##value", preview)) {
        for (std::size_t i = 0; i < spec.choices.size(); ++i)
          if (ImGui::Selectable(spec.choices[i].c_str(), static_cast<int>(i) == index))
            requests.changes.emplace_back(id, static_cast<double>(i));
        ImGui::EndCombo();
      }
      break;
    }
  }
  const ImVec2 min = ImGui::GetItemRectMin(), max = ImGui::GetItemRectMax();
  rects_[static_cast<std::size_t>(id)] = {min.x, min.y, max.x, max.y, true};
  if (ImGui::IsItemHovered() && !spec.description.empty()) ImGui::SetTooltip("%s", spec.description.c_str());
  // Right click: learn this very slider, reset it, or give it an LFO.
  if (ImGui::BeginPopupContextItem("context")) {
    if (ImGui::MenuItem("learn (move a MIDI control, or play a band)")) requests.learn = id;
    if (ImGui::MenuItem("reset to default")) requests.changes.emplace_back(id, spec.default_value);
    ImGui::EndPopup();
  }
  ImGui::PopID();
}

void ControlPanel::draw_lfo_popup(const live::ParamSet& params, live::ParamId id, PanelRequests& requests) {
  PanelLfo& edit = lfo_edits_[static_cast<std::size_t>(id)];
  const bool active = lfos_[static_cast<std::size_t>(id)].has_value();
  ImGui::PushID(id);
  if (ImGui::SmallButton(active ? "~on" : "~")) ImGui::OpenPopup("lfo");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("beat-synced LFO");
  if (ImGui::BeginPopup("lfo")) {
    ImGui::Text("LFO on %s", params.spec(id).name.c_str());
    bool edited = false;
    ImGui::SetNextItemWidth(140);
    edited |= ImGui::Combo("shape", &edit.shape, kLfoShapes, static_cast<int>(std::size(kLfoShapes)));
    float depth = static_cast<float>(edit.depth);
    ImGui::SetNextItemWidth(140);
    if (ImGui::SliderFloat("depth", &depth, 0.0f, 0.5f, "%.2f")) {
      edit.depth = depth;
      edited = true;
    }
    int division = 2;
    for (int i = 0; i < static_cast<int>(std::size(kLfoDivisions)); ++i)
      if (std::abs(kLfoDivisions[i] - edit.division) < 1e-9) division = i;
    ImGui::SetNextItemWidth(140);
    if (ImGui::Combo("cycle", &division, kLfoDivisionNames, static_cast<int>(std::size(kLfoDivisionNames)))) {
      edit.division = kLfoDivisions[division];
      edited = true;
    }
    if (edited || (!active && ImGui::Button("start"))) requests.lfo.emplace(id, edit);
    if (active && ImGui::Button("stop")) requests.lfo.emplace(id, std::nullopt);
    ImGui::EndPopup();
  }
  ImGui::PopID();
}

void ControlPanel::draw_parameter(const live::ParamSet& params, live::ParamId id, const PanelStatus& status,
                                  PanelRequests& requests) {
  const live::ParamSpec& spec = params.spec(id);
  const std::string_view name = short_name(spec.name);
  ImGui::AlignTextToFramePadding();
  ImGui::TextUnformatted(name.data(), name.data() + name.size());
  ImGui::SameLine(kNameWidth);
  const float buttons = 64.0f;
  const float available = ImGui::GetContentRegionAvail().x - buttons;
  // A value asked beyond what the cube keeps: the slider in the warning colour, held at its end, and why.
  const ReachMark& mark = reach_[static_cast<std::size_t>(id)];
  if (mark.beyond) ImGui::PushStyleColor(ImGuiCol_FrameBg, ImVec4(0.55f, 0.25f, 0.05f, 1.0f));
  const float mean_width = spec.variance >= 0 ? available - kVarianceWidth - ImGui::GetStyle().ItemSpacing.x : available;
  draw_slider(params, id, mean_width, requests);
  if (mark.beyond) {
    ImGui::PopStyleColor();
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s (held at the cube's end)", mark.note.data());
  }
  if (spec.variance >= 0) {
    ImGui::SameLine();
    draw_slider(params, spec.variance, kVarianceWidth, requests);
  }
  ImGui::SameLine();
  ImGui::PushID(id);
  const bool learning = status.learning && *status.learning == id;
  if (learning) {
    ImGui::PushStyleColor(ImGuiCol_Button, ImVec4(0.85f, 0.45f, 0.1f, 1.0f));
    if (ImGui::SmallButton("...")) requests.cancel_learn = true;
    ImGui::PopStyleColor();
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("move a MIDI control, or play a band of the sound in (--audio-in), to bind it; click to cancel");
  } else {
    if (ImGui::SmallButton("L")) requests.learn = id;
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("learn: bind the next MIDI control moved");
  }
  const ImVec2 min = ImGui::GetItemRectMin(), max = ImGui::GetItemRectMax();
  learn_rects_[static_cast<std::size_t>(id)] = {min.x, min.y, max.x, max.y, true};
  ImGui::PopID();
  ImGui::SameLine();
  draw_lfo_popup(params, id, requests);
  if (mark.beyond) ImGui::TextColored(kBeyondColour, "%s", mark.note.data());
}

// Restart, then a row of set-cue and a row of jump buttons, one a cue point.
void ControlPanel::draw_transport_buttons(PanelRequests& requests) {
  const auto placed = [] {
    const ImVec2 min = ImGui::GetItemRectMin(), max = ImGui::GetItemRectMax();
    return Rect{min.x, min.y, max.x, max.y, true};
  };
  ImGui::PushID("transport buttons");
  if (ImGui::Button("restart")) requests.restart = true;
  restart_rect_ = placed();
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("play from the loop's in point (its out point in reverse)");
  for (int row = 0; row < 2; ++row) {
    const bool set = row == 0;
    ImGui::AlignTextToFramePadding();
    ImGui::TextUnformatted(set ? "set cue" : "jump to");
    ImGui::SameLine(kNameWidth);
    for (int n = 0; n < kTransportCues; ++n) {
      if (n > 0) ImGui::SameLine();
      char label[16];
      std::snprintf(label, sizeof label, "%d##%s", n, set ? "set" : "jump");
      if (ImGui::SmallButton(label)) (set ? requests.set_cue : requests.jump_cue) = n;
      (set ? set_cue_rects_ : jump_rects_)[static_cast<std::size_t>(n)] = placed();
    }
  }
  ImGui::PopID();
}

void ControlPanel::begin_draw() {
  for (Rect& rect : rects_) rect.shown = false;
  for (Rect& rect : learn_rects_) rect.shown = false;
  preset_name_rect_.shown = false;
  restart_rect_.shown = false;
  for (Rect& rect : set_cue_rects_) rect.shown = false;
  for (Rect& rect : jump_rects_) rect.shown = false;
}

void ControlPanel::draw(const live::ParamSet& params, const PanelStatus& status, PanelRequests& requests) {
  begin_draw();
  refresh_reach(params);
  if (!visible_) return;

  const ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos(ImVec2(io.DisplaySize.x - kPanelWidth - 8.0f, 8.0f), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize(ImVec2(kPanelWidth, std::min(io.DisplaySize.y - 16.0f, 380.0f)), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowBgAlpha(0.82f);
  if (ImGui::Begin("Cubism", nullptr, ImGuiWindowFlags_NoSavedSettings)) draw_contents(params, status, requests, false);
  ImGui::End();
}

void ControlPanel::draw_in(const live::ParamSet& params, const PanelStatus& status, PanelRequests& requests, float x,
                           float y, float width, float height) {
  begin_draw();
  refresh_reach(params);
  ImGui::SetNextWindowPos(ImVec2(x, y));
  ImGui::SetNextWindowSize(ImVec2(width, height));
  if (ImGui::Begin("Cubism", nullptr,
                   ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize |
                       ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoBringToFrontOnFocus))
    draw_contents(params, status, requests, true);
  ImGui::End();
}

void ControlPanel::draw_contents(const live::ParamSet& params, const PanelStatus& status, PanelRequests& requests,
                                 bool docked) {

  // The engine at a glance.
  ImGui::Text("%.0f fps out, %.0f in   look-ahead %d   dropped %lld", status.output_fps, status.input_fps,
              status.lookahead, static_cast<long long>(status.dropped));
  if (status.control_latency_ms > 0.0) {
    ImGui::SameLine();
    ImGui::Text("  latency %.0f ms", status.control_latency_ms);
  }
  if (ImGui::Button(status.frozen ? "release" : "freeze")) requests.toggle_freeze = true;
  ImGui::SameLine();
  if (ImGui::Button(status.fullscreen ? "window" : "fullscreen")) requests.toggle_fullscreen = true;
  ImGui::SameLine();
  char style_preview[64];
  std::snprintf(style_preview, sizeof style_preview, "%.*s", static_cast<int>(status.style.size()),
                status.style.data());
  ImGui::SetNextItemWidth(150);
  if (ImGui::BeginCombo("style", style_preview)) {
    for (std::size_t i = 0; i < status.styles.size(); ++i) {
      char name[64];
      std::snprintf(name, sizeof name, "%.*s", static_cast<int>(status.styles[i].size()), status.styles[i].data());
      if (ImGui::Selectable(name, status.styles[i] == status.style)) requests.style = i;
    }
    ImGui::EndCombo();
  }

  // Tempo: BPM and the beat of the bar, which steps once a beat (a still
  // panel stays cached; see GuiLayer), and the tap.
  const int beat = static_cast<int>(std::floor(status.beats)) % 4;
  char beat_text[32];
  std::snprintf(beat_text, sizeof beat_text, "beat %d", (beat + 4) % 4 + 1);
  ImGui::Text("%.1f BPM (%.*s)", status.bpm, static_cast<int>(status.tempo_source.size()), status.tempo_source.data());
  ImGui::SameLine();
  ImGui::ProgressBar(static_cast<float>((beat + 4) % 4 + 1) / 4.0f, ImVec2(120, 0), beat_text);
  ImGui::SameLine();
  if (ImGui::Button("tap")) requests.tap = true;

  // Presets of the active style.
  if (ImGui::CollapsingHeader("presets", ImGuiTreeNodeFlags_DefaultOpen)) {
    ImGui::SetNextItemWidth(120);
    ImGui::SliderFloat("fade s", &fade_seconds_, 0.0f, 10.0f, "%.1f");
    for (std::size_t i = 0; i < status.presets.size(); ++i) {
      if (i % 4 != 0) ImGui::SameLine();
      ImGui::PushID(static_cast<int>(i));
      if (ImGui::Button(status.presets[i].c_str())) {
        requests.preset = i;
        requests.preset_fade_seconds = fade_seconds_;
      }
      ImGui::PopID();
    }
    ImGui::SetNextItemWidth(160);
    const bool entered = ImGui::InputTextWithHint("##preset name", "new preset name", preset_name_.data(),
                                                  preset_name_.size(), ImGuiInputTextFlags_EnterReturnsTrue);
    const ImVec2 field_min = ImGui::GetItemRectMin(), field_max = ImGui::GetItemRectMax();
    preset_name_rect_ = {field_min.x, field_min.y, field_max.x, field_max.y, true};
    ImGui::SameLine();
    if ((ImGui::Button("save") || entered) && preset_name_[0] != '\0') requests.save_preset = preset_name_.data();
    if (!status.preset_message.empty())
      ImGui::TextUnformatted(status.preset_message.data(), status.preset_message.data() + status.preset_message.size());
  }

  // The parameters, one section per prefix; mean and spread side by side.
  for (const Section& section : sections_) {
    // Layer b's sections start closed: a second copy of every style's controls.
    const bool layer_b = section.title.substr(0, 2) == "b.";
    if (docked && !shown_docked(section.title, status)) continue;
    if (!ImGui::CollapsingHeader(section.title.c_str(), layer_b && !docked ? 0 : ImGuiTreeNodeFlags_DefaultOpen))
      continue;
    for (live::ParamId id : section.means) draw_parameter(params, id, status, requests);
    if (status.transport && section.title == "transport") draw_transport_buttons(requests);
  }

  // What the controllers sent, newest last.
  if (ImGui::CollapsingHeader("MIDI / OSC / HID monitor")) {
    ImGui::Text("midi %llu  osc %llu  hid %llu  bad %llu  coalesced %llu",
                static_cast<unsigned long long>(status.midi_events), static_cast<unsigned long long>(status.osc_events),
                static_cast<unsigned long long>(status.hid_events), static_cast<unsigned long long>(status.bad_events),
                static_cast<unsigned long long>(status.coalesced));
    ImGui::BeginChild("monitor", ImVec2(0, 110), true);
    for (std::string_view line : status.monitor) ImGui::TextUnformatted(line.data(), line.data() + line.size());
    if (ImGui::GetScrollY() >= ImGui::GetScrollMaxY()) ImGui::SetScrollHereY(1.0f);
    ImGui::EndChild();
  }
  if (!status.key_hints.empty())
    ImGui::TextWrapped("%.*s", static_cast<int>(status.key_hints.size()), status.key_hints.data());
}

OffscreenGui::OffscreenGui(int width, int height) : width_(width), height_(height) {
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;
  io.DisplaySize = ImVec2(static_cast<float>(width), static_cast<float>(height));
  ImGui_ImplOpenGL3_Init("#version 330 core");
  layer_ = std::make_unique<GuiLayer>();
}

OffscreenGui::~OffscreenGui() {
  layer_.reset();
  ImGui_ImplOpenGL3_Shutdown();
  ImGui::DestroyContext();
}

void OffscreenGui::set_mouse(float x, float y, bool down) {
  ImGuiIO& io = ImGui::GetIO();
  io.MousePos = ImVec2(x, y);
  io.MouseDown[0] = down;
}

void OffscreenGui::new_frame(float seconds_since_last) {
  ImGuiIO& io = ImGui::GetIO();
  io.DisplaySize = ImVec2(static_cast<float>(width_), static_cast<float>(height_));
  io.DeltaTime = seconds_since_last > 0.0f ? seconds_since_last : 1.0f / 60.0f;
  ImGui_ImplOpenGL3_NewFrame();
  ImGui::NewFrame();
}

void OffscreenGui::render(RenderTarget& target) {
  ImGui::Render();
  layer_->draw(ImGui::GetDrawData(), target.framebuffer(), target.width(), target.height());
  target.invalidate();
}

std::uint64_t OffscreenGui::redraws() const { return layer_->redraws(); }

}  // namespace cubism::render
