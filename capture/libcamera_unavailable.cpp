// libcamera left out (CUBISM_WITH_LIBCAMERA=OFF): the interface of
// libcamera_source.hpp, each call refusing with one line.
#include "capture/built_without.hpp"
#include "capture/libcamera_source.hpp"

namespace cubism::capture {

std::unique_ptr<FrameSource> make_libcamera_source(const std::string& target, const SourceOptions&, std::string& error) {
  error = "libcamera:" + target + ": " + built_without("libcamera", "CUBISM_WITH_LIBCAMERA");
  return nullptr;
}

std::vector<std::string> list_libcamera_cameras(std::string& error) {
  error = built_without("libcamera", "CUBISM_WITH_LIBCAMERA");
  return {};
}

}  // namespace cubism::capture
