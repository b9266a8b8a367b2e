// Output specs and region views. See output_view.hpp.
#include "render/output_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace cubism::render {

namespace {

std::vector<std::string> split(const std::string& text, char by) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find(by, start);
    parts.push_back(text.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) return parts;
    start = end + 1;
  }
}

bool parse_fraction(const std::string& text, double& value) {
  if (text.empty()) return false;
  char* end = nullptr;
  value = std::strtod(text.c_str(), &end);
  return end && *end == '\0' && std::isfinite(value);
}

}  // namespace

std::string parse_output_spec(const std::string& text, OutputSpec& spec) {
  spec = OutputSpec{};
  spec.text = text;
  const std::string said = "--output " + text + ": ";
  if (text.empty()) return "--output: empty (give view=..., and where it goes: window, monitor=M, record=FILE, v4l2=DEVICE)";
  std::string view = "full";
  double overlap = 0.0;
  bool overlap_given = false;
  for (const std::string& item : split(text, ',')) {
    const std::size_t equals = item.find('=');
    const std::string key = item.substr(0, equals);
    const std::string value = equals == std::string::npos ? std::string() : item.substr(equals + 1);
    if (key == "window" && equals == std::string::npos) {
      spec.window = true;
      continue;
    }
    if (equals == std::string::npos || value.empty())
      return said + "\"" + item + "\" is not KEY=VALUE (keys: view, overlap, window, monitor, mapping, record, v4l2, out)";
    if (key == "view") view = value;
    else if (key == "overlap") {
      if (!parse_fraction(value, overlap) || overlap < 0.0 || overlap > 0.5)
        return said + "overlap " + value + ": must be a fraction 0..0.5 of the picture's width";
      overlap_given = true;
    } else if (key == "monitor") {
      spec.monitor = value;
      spec.window = true;
    } else if (key == "mapping") spec.mapping = value;
    else if (key == "record") spec.record = value;
    else if (key == "v4l2") spec.v4l2 = value;
    else if (key == "out") spec.out = value;
    else return said + "no key \"" + key + "\" (keys: view, overlap, window, monitor, mapping, record, v4l2, out)";
  }
  OutputView& v = spec.view;
  if (view == "full") v.kind = OutputView::Kind::full;
  else if (view == "a") v.kind = OutputView::Kind::a;
  else if (view == "b") v.kind = OutputView::Kind::b;
  else if (view == "left" || view == "right") {
    v.kind = OutputView::Kind::region;
    v.width = 0.5 + overlap / 2.0;
    v.x = view == "left" ? 0.0 : 1.0 - v.width;
  } else if (view.rfind("region:", 0) == 0) {
    const std::vector<std::string> numbers = split(view.substr(7), ':');
    double r[4] = {};
    bool ok = numbers.size() == 4;
    for (std::size_t i = 0; ok && i < 4; ++i) ok = parse_fraction(numbers[i], r[i]);
    if (!ok || r[0] < 0 || r[1] < 0 || r[2] <= 0 || r[3] <= 0 || r[0] + r[2] > 1.0 + 1e-9 || r[1] + r[3] > 1.0 + 1e-9)
      return said + "view " + view + ": must be region:X:Y:W:H, fractions of the picture (0..1, y down) inside it";
    v = {OutputView::Kind::region, r[0], r[1], r[2], r[3]};
  } else
    return said + "view " + view + ": must be full, a, b, left, right or region:X:Y:W:H";
  if (overlap_given && view != "left" && view != "right") return said + "overlap is for view=left or view=right";
  if (!spec.window && !spec.has_sink()) spec.window = true;
  return {};
}

PixelRect region_pixels(const OutputView& view, int width, int height) {
  if (view.kind != OutputView::Kind::region) return {0, 0, width, height};
  const int x0 = std::clamp(static_cast<int>(std::lround(view.x * width)), 0, width - 1);
  const int y0 = std::clamp(static_cast<int>(std::lround(view.y * height)), 0, height - 1);
  const int x1 = std::clamp(static_cast<int>(std::lround((view.x + view.width) * width)), x0 + 1, width);
  const int y1 = std::clamp(static_cast<int>(std::lround((view.y + view.height) * height)), y0 + 1, height);
  return {x0, y0, x1 - x0, y1 - y0};
}

RegionCopy::RegionCopy(const OutputView& view, int picture_width, int picture_height)
    : rect_(region_pixels(view, picture_width, picture_height)), target_(rect_.width, rect_.height) {}

// GL rows run bottom up: the region's top row y is row height - y - 1.
RenderTarget& RegionCopy::copy(const RenderTarget& picture) {
  const int bottom = picture.height() - (rect_.y + rect_.height);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, picture.framebuffer());
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, target_.framebuffer());
  glDisable(GL_SCISSOR_TEST);
  glBlitFramebuffer(rect_.x, bottom, rect_.x + rect_.width, bottom + rect_.height, 0, 0, rect_.width, rect_.height,
                    GL_COLOR_BUFFER_BIT, GL_NEAREST);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  target_.invalidate();
  return target_;
}

}  // namespace cubism::render
