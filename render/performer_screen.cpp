// The performer's screen: see performer_screen.hpp.
#include "render/performer_screen.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <utility>

#include <imgui.h>

#include "render/gl.hpp"
#include "render/render_target.hpp"

namespace cubism::render {
namespace {

constexpr float kGap = 8.0f;
constexpr ImGuiWindowFlags kFixed = ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove |
                                    ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoBringToFrontOnFocus;

// A preview is opaque whatever alpha the picture holds: blending off while its quad is drawn.
void blend_off(const ImDrawList*, const ImDrawCmd*) { glDisable(GL_BLEND); }

ImTextureID texture_of(const RenderTarget& picture) {
  return reinterpret_cast<ImTextureID>(static_cast<std::uintptr_t>(picture.colour_texture()));
}

}  // namespace

std::unique_ptr<PerformerScreen> PerformerScreen::open(const ControlScreen& screen, WindowContext& output,
                                                       std::string& error, bool& bad_input) {
  WindowOptions options;
  options.title = "Cubism: performer";
  options.share_with = &output;
  options.vsync = false;  // the output's swap paces the show
  options.width = 1280;
  options.height = 800;
  if (screen.kind == ControlScreen::Kind::monitor) {
    options.fullscreen = true;
    options.monitor = screen.monitor;
  } else {  // beside the output
    int x = 0, y = 0, width = 0, height = 0;
    output.frame_on_screen(x, y, width, height);
    options.x = x + width + static_cast<int>(kGap);
    options.y = y;
  }
  std::unique_ptr<PerformerScreen> made(new PerformerScreen());
  made->window_ = WindowContext::open(options, error, bad_input);
  made->output_ = &output;
  output.make_current();
  if (!made->window_) return nullptr;
  made->window_->want_cursor(true);  // fullscreen too: the performer points at it
  return made;
}

PerformerScreen::~PerformerScreen() {
  window_.reset();  // makes the output's context current again
}

bool PerformerScreen::draw(const PerformerView& view, ControlPanel& panel, const live::ParamSet& params,
                           const PanelStatus& status, PanelRequests& requests, bool now) {
  const auto time = std::chrono::steady_clock::now();
  if (!now && draws_ > 0 && time - last_draw_ < std::chrono::duration<double>(1.0 / kMaxRedrawsPerSecond)) return false;
  last_draw_ = time;
  window_->make_current();
  int width = 0, height = 0;
  window_->framebuffer_size(width, height);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glViewport(0, 0, width, height);
  glDisable(GL_SCISSOR_TEST);
  glClearColor(0.06f, 0.06f, 0.07f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  window_->begin_gui();
  const ImVec2 size = ImGui::GetIO().DisplaySize;
  const float panel_width = std::clamp(size.x * 0.42f, std::min(380.0f, size.x * 0.5f), 620.0f);
  const float left = std::max(0.0f, size.x - panel_width - 3.0f * kGap);
  const float previews = std::min(size.y * 0.62f, left * 0.5f * 9.0f / 16.0f * 2.0f + 48.0f);
  ShownPreview shown;
  draw_previews(view, kGap, kGap, left, previews, shown);
  shown.free_x = 2.0f * kGap;
  shown.free_y = 3.0f * kGap + previews;
  draw_status(view, status, kGap, 2.0f * kGap + previews, left, std::max(0.0f, size.y - previews - 3.0f * kGap));
  panel.draw_in(params, status, requests, size.x - panel_width - kGap, kGap, panel_width, size.y - 2.0f * kGap);
  if (view.over_shown) view.over_shown(shown);
  ++draws_;
  window_->end_frame(true);  // the previews change every frame: no cache
  output_->make_current();
  return true;
}

void PerformerScreen::draw_previews(const PerformerView& view, float x, float y, float width, float height,
                                    ShownPreview& shown) {
  ImGui::SetNextWindowPos(ImVec2(x, y));
  ImGui::SetNextWindowSize(ImVec2(width, height));
  if (ImGui::Begin("previews", nullptr, kFixed)) {
    ImDrawList* list = ImGui::GetWindowDrawList();
    shown.draw_list = list;
    shown.hovered = ImGui::IsWindowHovered();
    const ImVec2 origin = ImGui::GetCursorScreenPos();
    const ImVec2 room = ImGui::GetContentRegionAvail();
    const float line = ImGui::GetTextLineHeightWithSpacing();
    const float cell_width = (room.x - kGap) / 2.0f, cell_height = (room.y - kGap) / 2.0f;
    for (std::size_t i = 0; i < view.previews.size(); ++i) {
      const Preview& preview = view.previews[i];
      const ImVec2 cell(origin.x + static_cast<float>(i % 2) * (cell_width + kGap),
                        origin.y + static_cast<float>(i / 2) * (cell_height + kGap));
      list->AddText(cell, ImGui::GetColorU32(ImGuiCol_Text), preview.label);
      const ImVec2 box0(cell.x, cell.y + line), box1(cell.x + cell_width, cell.y + cell_height);
      list->AddRectFilled(box0, box1, IM_COL32(0, 0, 0, 255));
      if (!(box1.x - box0.x > 4.0f && box1.y - box0.y > 4.0f)) continue;
      if (!preview.picture || preview.picture->width() <= 0 || preview.picture->height() <= 0) {
        const ImVec2 text = ImGui::CalcTextSize(preview.absent);
        list->AddText(ImVec2((box0.x + box1.x - text.x) / 2.0f, (box0.y + box1.y - text.y) / 2.0f),
                      IM_COL32(150, 150, 150, 255), preview.absent);
        continue;
      }
      // Letterboxed in its box, the picture's rows bottom up (GL).
      const float aspect = static_cast<float>(preview.picture->width()) / static_cast<float>(preview.picture->height());
      float w = box1.x - box0.x, h = w / aspect;
      if (h > box1.y - box0.y) {
        h = box1.y - box0.y;
        w = h * aspect;
      }
      const ImVec2 p0(std::floor((box0.x + box1.x - w) / 2.0f), std::floor((box0.y + box1.y - h) / 2.0f));
      list->AddCallback(&blend_off, nullptr);
      list->AddImage(texture_of(*preview.picture), p0, ImVec2(p0.x + w, p0.y + h), ImVec2(0, 1), ImVec2(1, 0));
      list->AddCallback(ImDrawCallback_ResetRenderState, nullptr);
      if (i == 0) {
        shown.has_picture = true;
        shown.x = p0.x;
        shown.y = p0.y;
        shown.width = w;
        shown.height = h;
      }
    }
  }
  ImGui::End();
}

void PerformerScreen::draw_status(const PerformerView& view, const PanelStatus& status, float x, float y, float width,
                                  float height) {
  ImGui::SetNextWindowPos(ImVec2(x, y));
  ImGui::SetNextWindowSize(ImVec2(width, height));
  if (ImGui::Begin("status", nullptr, kFixed)) {
    // The tempo: BPM large, the beat of the bar lit.
    ImGui::SetWindowFontScale(1.8f);
    ImGui::Text("%.1f BPM", status.bpm);
    ImGui::SetWindowFontScale(1.0f);
    ImGui::SameLine();
    const int beat = ((static_cast<int>(std::floor(status.beats)) % 4) + 4) % 4;
    ImDrawList* list = ImGui::GetWindowDrawList();
    const ImVec2 at = ImGui::GetCursorScreenPos();
    const float box = ImGui::GetFrameHeight();
    for (int i = 0; i < 4; ++i) {
      const ImVec2 p0(at.x + 12.0f + static_cast<float>(i) * (box + 6.0f), at.y + 4.0f);
      list->AddRectFilled(p0, ImVec2(p0.x + box, p0.y + box),
                          i == beat ? IM_COL32(240, 170, 40, 255) : IM_COL32(60, 60, 66, 255), 3.0f);
    }
    ImGui::Dummy(ImVec2(12.0f + 4.0f * (box + 6.0f), box + 8.0f));
    ImGui::SameLine();
    ImGui::AlignTextToFramePadding();
    ImGui::Text("%.*s", static_cast<int>(status.tempo_source.size()), status.tempo_source.data());
    // The meters.
    ImGui::Text("output %.1f fps   input %.1f fps   dropped %lld   look-ahead %d frames", status.output_fps,
                status.input_fps, static_cast<long long>(status.dropped), status.lookahead);
    // The audio meters: the level bar with the peak, the three bands, the
    // onset and beat lamps and the detected tempo; "none" without an audio input.
    ImGui::TextUnformatted("audio");
    ImGui::SameLine();
    if (view.audio.present) {
      const AudioLevels& a = view.audio;
      char label[48];
      std::snprintf(label, sizeof label, "peak %.2f", a.peak);
      const float bar = std::min(240.0f, width * 0.5f);
      ImGui::ProgressBar(std::clamp(a.rms, 0.0f, 1.0f), ImVec2(bar, 0.0f), label);
      ImGui::SameLine();
      // The lamps: onset and beat, lit a moment after each.
      ImDrawList* lamps = ImGui::GetWindowDrawList();
      const ImVec2 lamp_at = ImGui::GetCursorScreenPos();
      const float r = ImGui::GetFrameHeight() * 0.35f;
      const std::pair<bool, const char*> lit[] = {{a.onset, "onset"}, {a.beat, "beat"}};
      float lamp_x = lamp_at.x + r;
      for (const auto& [on, name] : lit) {
        lamps->AddCircleFilled(ImVec2(lamp_x, lamp_at.y + ImGui::GetFrameHeight() * 0.5f), r,
                               on ? IM_COL32(240, 170, 40, 255) : IM_COL32(60, 60, 66, 255));
        lamps->AddText(ImVec2(lamp_x + r + 4.0f, lamp_at.y + ImGui::GetStyle().FramePadding.y),
                       ImGui::GetColorU32(ImGuiCol_Text), name);
        lamp_x += 2.0f * r + 8.0f + ImGui::CalcTextSize(name).x + 10.0f;
      }
      ImGui::Dummy(ImVec2(lamp_x - lamp_at.x, ImGui::GetFrameHeight()));
      ImGui::SameLine();
      ImGui::AlignTextToFramePadding();
      if (!a.connected) ImGui::TextColored(ImVec4(0.95f, 0.6f, 0.2f, 1.0f), "looking for the device");
      else if (a.bpm > 0.0f) ImGui::Text("%.1f BPM heard (confidence %.2f)", a.bpm, a.confidence);
      else ImGui::TextDisabled("no tempo heard yet");
      // The bands, each a bar a third of the level's width.
      const float band = (bar - 2.0f * ImGui::GetStyle().ItemSpacing.x) / 3.0f;
      const std::pair<float, const char*> bands[] = {{a.low, "low"}, {a.mid, "mid"}, {a.high, "high"}};
      ImGui::Dummy(ImVec2(ImGui::CalcTextSize("audio").x, 0.0f));
      for (const auto& [value, name] : bands) {
        ImGui::SameLine();
        ImGui::ProgressBar(std::clamp(value, 0.0f, 1.0f), ImVec2(band, 0.0f), name);
      }
    } else {
      ImGui::TextDisabled("none");
    }
    if (status.frozen) {
      ImGui::SameLine();
      ImGui::TextColored(ImVec4(0.95f, 0.6f, 0.2f, 1.0f), "   FROZEN");
    }
    for (const std::string& message : view.messages)
      ImGui::TextColored(ImVec4(0.95f, 0.6f, 0.2f, 1.0f), "%s", message.c_str());
    // The log's last lines, newest at the bottom.
    ImGui::Separator();
    ImGui::TextUnformatted("log");
    ImGui::BeginChild("log", ImVec2(0, 0), true);
    if (view.log)
      for (std::size_t i = 0; i < view.log->count; ++i) ImGui::TextUnformatted(view.log->lines[i].data());
    if (ImGui::GetScrollY() >= ImGui::GetScrollMaxY()) ImGui::SetScrollHereY(1.0f);
    ImGui::EndChild();
  }
  ImGui::End();
}

}  // namespace cubism::render
