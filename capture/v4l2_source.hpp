// A V4L2 camera (`v4l2:/dev/video0`, `v4l2:NAME` for /dev/v4l/by-id/NAME,
// or `v4l2:CARD` for the first camera whose card name contains CARD):
// capabilities queried, the mode nearest the request negotiated (MJPEG,
// YUYV or NV12), mmap streaming with 4 buffers, RGB out, the driver's
// timestamps.
//
// A camera that vanishes (ENODEV, EIO, poll's POLLERR, or no frame for
// `stall_ms`) is not an error of the stream: next() says `timeout` while
// the source retries with back-off, finds the camera again by its identity
// (card name and bus info, under whatever /dev/videoN it now has),
// re-applies the mode and resumes; outages() counts them. With `wait`,
// open() accepts a camera that is not there yet the same way.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame.hpp"
#include "capture/frame_source.hpp"
#include "capture/pixel_convert.hpp"
#include "capture/reconnect_backoff.hpp"
#include "capture/v4l2_device.hpp"

namespace cubism::capture {

struct CameraMode {
  std::uint32_t fourcc = 0;  // V4L2_PIX_FMT_*
  int width = 0, height = 0;
  double fps = 0.0;
};

// "MJPG", "YUYV", ...
std::string fourcc_name(std::uint32_t fourcc);
// Every mode the open device offers (formats x discrete sizes x intervals).
std::vector<CameraMode> list_camera_modes(V4l2Device& device);
// The mode nearest `request` among those this source can convert (MJPEG,
// YUYV, NV12): the size nearest in area and aspect, then the rate nearest
// (at least the request if one is), then MJPEG before YUYV before NV12.
// Returns false if none can be converted.
bool choose_camera_mode(const std::vector<CameraMode>& modes, const CameraRequest& request, CameraMode& chosen);

// The source for `v4l2:TARGET` on the system's devices; nullptr with `error`
// set if TARGET is empty (or, built without V4L2, always).
std::unique_ptr<FrameSource> make_v4l2_source(const std::string& target, const SourceOptions& options,
                                              std::string& error);

class V4l2Source final : public FrameSource {
 public:
  // `target`: what follows "v4l2:" in the URI.
  V4l2Source(std::string target, CameraRequest request, SourceOptions options, std::unique_ptr<V4l2Device> device);
  ~V4l2Source() override;

  std::string open() override;
  NextResult next(std::chrono::milliseconds timeout) override;
  void close() override;
  SourceInfo describe() const override;

  std::int64_t outages() const override { return outages_; }
  void apply_controls(const CameraControls& controls) override;
  const std::string& node() const { return node_; }  // the /dev/videoN in use
  const CameraMode& mode() const { return mode_; }

 private:
  struct Buffer {
    void* address = nullptr;
    std::size_t length = 0;
  };
  // Finds the camera the target names (a node, a by-id name, a card name) and starts it streaming. "" or why not.
  std::string locate_and_start();
  // Opens `path`, checks it captures and streams, records its identity. "" or why not.
  std::string open_node(const std::string& path);
  // Negotiates (first time) or re-applies the mode, maps the buffers, starts streaming. "" or why not.
  std::string start_streaming();
  void stop_streaming();
  // Where the camera is now: the node it had, or any node with its identity.
  std::string find_again();
  void lose(const std::string& why);  // into the reconnecting state
  bool try_reconnect();
  bool convert(const Buffer& buffer, std::size_t used, PixelBuffer& out);
  // Sets one control to `fraction` of its range (or to `value` itself when absolute); false if the camera lacks it.
  bool set_control(std::uint32_t id, double value, bool fraction);

  std::string target_;
  CameraRequest request_;
  SourceOptions options_;
  std::unique_ptr<V4l2Device> device_;
  std::string uri_, node_, card_, bus_;
  CameraMode mode_;
  bool negotiated_ = false;
  std::size_t bytes_per_line_ = 0;
  std::vector<Buffer> buffers_;
  bool streaming_ = false;
  bool reconnecting_ = false;
  std::chrono::steady_clock::time_point last_frame_{};
  ReconnectBackoff backoff_;
  std::atomic<std::int64_t> outages_{0};  // read by other threads (stats)
  std::int64_t next_index_ = 0;
  FramePool pool_{6};
  JpegDecoder jpeg_;
  bool has_controls_ = false;
  CameraControls controls_;
};

}  // namespace cubism::capture

namespace cubism::capture {

// A capture device as `cubism devices` lists it.
struct CameraListing {
  std::string uri;   // "v4l2:/dev/video0"
  std::string card;  // its name
  std::string bus;   // where it is plugged in
  std::vector<CameraMode> modes;
};
// The V4L2 cameras there are now (nodes that capture and stream), in node order.
std::vector<CameraListing> list_v4l2_cameras(V4l2Device& device);

}  // namespace cubism::capture
