// make_source: turns an input URI (docs/architecture.md, "Names") into the FrameSource that reads it.
#include <string_view>

#include "capture/file_source.hpp"
#include "capture/frame_source.hpp"
#include "capture/libcamera_source.hpp"
#include "capture/network_source.hpp"
#include "capture/synthetic_source.hpp"
#include "capture/v4l2_source.hpp"

namespace cubism::capture {

std::unique_ptr<FrameSource> make_source(const std::string& uri, const SourceOptions& options, std::string& error) {
  const std::string_view text(uri);
  if (text.empty()) {
    error = "empty input (expected a file path, synth:NAME, v4l2:DEVICE or libcamera:ID)";
    return nullptr;
  }
  if (text.starts_with("synth:")) {
    std::optional<SyntheticSpec> spec = parse_synthetic_uri(uri, error);
    if (!spec) return nullptr;
    return std::make_unique<SyntheticSource>(std::move(*spec), options);
  }
  if (text.starts_with("v4l2:")) return make_v4l2_source(uri.substr(5), options, error);
  if (text.starts_with("libcamera:")) return make_libcamera_source(uri.substr(10), options, error);
  if (is_network_uri(uri)) return std::make_unique<NetworkSource>(uri, options);
  return std::make_unique<FileSource>(uri, options);
}

}  // namespace cubism::capture
