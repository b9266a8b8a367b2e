// What a run needs besides its frame loop (live_show.cpp, render_show.cpp):
// sizes from the command line, and the input played when none is named.
#include "app/session.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "capture/libcamera_source.hpp"
#include "capture/v4l2_source.hpp"
#include "live/data_paths.hpp"

namespace cubism::app {

bool parse_size(const std::string& text, int& width, int& height) {
  const std::size_t x = text.find('x');
  if (x == std::string::npos || x == 0 || x + 1 >= text.size()) return false;
  auto digits = [](const std::string& s) { return !s.empty() && s.size() <= 5 && std::all_of(s.begin(), s.end(), ::isdigit); };
  const std::string w = text.substr(0, x), h = text.substr(x + 1);
  if (!digits(w) || !digits(h)) return false;
  width = std::stoi(w);
  height = std::stoi(h);
  return width >= 16 && height >= 16 && width <= 8192 && height <= 8192;
}

std::string first_camera() {
  auto system = capture::make_system_v4l2();
  if (const auto cameras = capture::list_v4l2_cameras(*system); !cameras.empty()) return cameras.front().uri;
  std::string error;
  if (!capture::list_libcamera_cameras(error).empty()) return "libcamera:0";
  return {};
}

std::string default_input() {
  const char* folder = std::getenv("CUBISM_RECORDINGS");
  for (const char* name : {"street-640x480.mp4", "ball-320x240.mp4", "testsrc-320x240.mp4"}) {
    const std::filesystem::path clip = folder && *folder ? std::filesystem::path(folder) / name
                                                         : live::find_data(std::filesystem::path("recordings") / name);
    std::error_code ec;
    if (!clip.empty() && std::filesystem::is_regular_file(clip, ec)) return clip.string();
  }
  return "synth:ball";
}

}  // namespace cubism::app
