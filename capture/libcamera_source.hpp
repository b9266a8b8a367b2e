// A libcamera camera (`libcamera:0` by index, or `libcamera:ID` by its
// id), for Raspberry Pi-style cameras: the camera manager, a viewfinder
// stream at the request's size (RGB888, YUYV or NV12, whichever the
// pipeline gives nearest), a loop of requests, RGB out. A camera whose
// requests stop completing (cancelled, or nothing for `stall_ms`) is lost:
// next() says `timeout` while the source reopens it by id with back-off.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.hpp"

namespace cubism::capture {

// The source for `libcamera:TARGET`; nullptr with `error` set if TARGET is malformed.
std::unique_ptr<FrameSource> make_libcamera_source(const std::string& target, const SourceOptions& options,
                                                   std::string& error);

// The cameras libcamera sees, one line each ("0: ID (model) WxH formats"), for `cubism devices`.
// `error`: why none could be listed (the manager did not start).
std::vector<std::string> list_libcamera_cameras(std::string& error);

}  // namespace cubism::capture
