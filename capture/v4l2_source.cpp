// The V4L2 camera source: see v4l2_source.hpp.
#include "capture/v4l2_source.hpp"

#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <thread>

namespace cubism::capture {
namespace {

using Clock = std::chrono::steady_clock;

bool convertible(std::uint32_t fourcc) {
  return fourcc == V4L2_PIX_FMT_MJPEG || fourcc == V4L2_PIX_FMT_YUYV || fourcc == V4L2_PIX_FMT_NV12;
}

int preference(std::uint32_t fourcc) {
  return fourcc == V4L2_PIX_FMT_MJPEG ? 0 : fourcc == V4L2_PIX_FMT_YUYV ? 1 : 2;
}

std::string errno_text(int error) { return std::strerror(error); }

// Why opening a node failed, as a user can act on it.
std::string open_error(const std::string& path, int error) {
  switch (error) {
    case ENOENT:
    case ENODEV:
    case ENXIO: return path + ": no such camera";
    case EACCES:
    case EPERM: return path + ": no permission (is this user in the video group?)";
    case EBUSY: return path + ": busy (another program is using the camera)";
    default: return path + ": " + errno_text(error);
  }
}

std::string text_of(const std::uint8_t* bytes, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(bytes), strnlen(reinterpret_cast<const char*>(bytes), size));
}

}  // namespace

std::string fourcc_name(std::uint32_t fourcc) {
  std::string name;
  for (int i = 0; i < 4; ++i) name += static_cast<char>((fourcc >> (8 * i)) & 0xff);
  return name;
}

std::vector<CameraMode> list_camera_modes(V4l2Device& device) {
  std::vector<CameraMode> modes;
  for (std::uint32_t f = 0;; ++f) {
    v4l2_fmtdesc format{};
    format.index = f;
    format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (device.ioctl(VIDIOC_ENUM_FMT, &format) != 0) break;  // EINVAL: past the last
    for (std::uint32_t s = 0;; ++s) {
      v4l2_frmsizeenum size{};
      size.index = s;
      size.pixel_format = format.pixelformat;
      if (device.ioctl(VIDIOC_ENUM_FRAMESIZES, &size) != 0) break;
      std::vector<std::pair<int, int>> sizes;
      if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        sizes.emplace_back(size.discrete.width, size.discrete.height);
      } else {  // stepwise or continuous: its corners and the usual sizes within
        const auto& w = size.stepwise;
        for (auto [x, y] : {std::pair{640, 480}, std::pair{1280, 720}, std::pair{1920, 1080}})
          if (x >= static_cast<int>(w.min_width) && x <= static_cast<int>(w.max_width) &&
              y >= static_cast<int>(w.min_height) && y <= static_cast<int>(w.max_height))
            sizes.emplace_back(x, y);
        sizes.emplace_back(w.max_width, w.max_height);
      }
      for (auto [width, height] : sizes) {
        bool any = false;
        for (std::uint32_t i = 0;; ++i) {
          v4l2_frmivalenum interval{};
          interval.index = i;
          interval.pixel_format = format.pixelformat;
          interval.width = static_cast<std::uint32_t>(width);
          interval.height = static_cast<std::uint32_t>(height);
          if (device.ioctl(VIDIOC_ENUM_FRAMEINTERVALS, &interval) != 0) break;
          const v4l2_fract& fraction =
              interval.type == V4L2_FRMIVAL_TYPE_DISCRETE ? interval.discrete : interval.stepwise.min;
          if (fraction.numerator > 0)
            modes.push_back({format.pixelformat, width, height, static_cast<double>(fraction.denominator) / fraction.numerator});
          any = true;
          if (interval.type != V4L2_FRMIVAL_TYPE_DISCRETE) break;
        }
        if (!any) modes.push_back({format.pixelformat, width, height, 0.0});  // the driver does not say
      }
      if (size.type != V4L2_FRMSIZE_TYPE_DISCRETE) break;
    }
  }
  return modes;
}

bool choose_camera_mode(const std::vector<CameraMode>& modes, const CameraRequest& request, CameraMode& chosen) {
  bool found = false;
  double best = 0.0;
  const double area = static_cast<double>(request.width) * request.height;
  const double aspect = static_cast<double>(request.width) / request.height;
  for (const CameraMode& m : modes) {
    if (!convertible(m.fourcc) || m.width <= 0 || m.height <= 0) continue;
    // Size first (log area and aspect), then the rate (short of the request costs more than above it), then the format.
    const double size_cost = std::abs(std::log(m.width * static_cast<double>(m.height) / area)) +
                             std::abs(std::log(static_cast<double>(m.width) / m.height / aspect));
    const double fps = m.fps > 0 ? m.fps : request.fps;
    const double rate_cost = fps < request.fps - 0.5 ? std::log(request.fps / fps) * 2.0 : std::log(fps / request.fps) * 0.1;
    const double cost = size_cost * 100.0 + rate_cost * 10.0 + preference(m.fourcc);
    if (!found || cost < best) {
      found = true;
      best = cost;
      chosen = m;
    }
  }
  return found;
}

V4l2Source::V4l2Source(std::string target, CameraRequest request, SourceOptions options, std::unique_ptr<V4l2Device> device)
    : target_(std::move(target)),
      request_(request),
      options_(options),
      device_(std::move(device)),
      uri_("v4l2:" + target_),
      backoff_(request) {}

V4l2Source::~V4l2Source() { close(); }

std::string V4l2Source::open_node(const std::string& path) {
  if (const int error = device_->open(path); error != 0) return open_error("v4l2:" + path, error);
  v4l2_capability caps{};
  if (const int error = device_->ioctl(VIDIOC_QUERYCAP, &caps); error != 0) {
    device_->close();
    return path + ": not a V4L2 device (" + errno_text(error) + ")";
  }
  const std::uint32_t c = (caps.capabilities & V4L2_CAP_DEVICE_CAPS) ? caps.device_caps : caps.capabilities;
  if (!(c & V4L2_CAP_VIDEO_CAPTURE) || !(c & V4L2_CAP_STREAMING)) {
    device_->close();
    return path + ": not a camera that streams (no video capture with streaming I/O)";
  }
  const std::string card = text_of(caps.card, sizeof caps.card), bus = text_of(caps.bus_info, sizeof caps.bus_info);
  if (!card_.empty() && (card != card_ || bus != bus_)) {
    device_->close();
    return path + ": another camera (" + card + ")";
  }
  card_ = card;
  bus_ = bus;
  node_ = path;
  return {};
}

std::string V4l2Source::start_streaming() {
  if (!negotiated_) {
    const std::vector<CameraMode> modes = list_camera_modes(*device_);
    if (!choose_camera_mode(modes, request_, mode_)) {
      std::string offered;
      for (const CameraMode& m : modes)
        if (offered.find(fourcc_name(m.fourcc)) == std::string::npos) offered += (offered.empty() ? "" : ", ") + fourcc_name(m.fourcc);
      return uri_ + ": offers none of MJPEG, YUYV, NV12 (it has " + (offered.empty() ? std::string("none") : offered) + ")";
    }
  }
  v4l2_format format{};
  format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  format.fmt.pix.width = static_cast<std::uint32_t>(mode_.width);
  format.fmt.pix.height = static_cast<std::uint32_t>(mode_.height);
  format.fmt.pix.pixelformat = mode_.fourcc;
  format.fmt.pix.field = V4L2_FIELD_NONE;
  if (const int error = device_->ioctl(VIDIOC_S_FMT, &format); error != 0)
    return uri_ + ": cannot set " + fourcc_name(mode_.fourcc) + " " + std::to_string(mode_.width) + "x" +
           std::to_string(mode_.height) + (error == EBUSY ? ": busy (another program is using the camera)" : ": " + errno_text(error));
  if (format.fmt.pix.pixelformat != mode_.fourcc) return uri_ + ": the driver would not give " + fourcc_name(mode_.fourcc);
  mode_.width = static_cast<int>(format.fmt.pix.width);  // the driver's nearest
  mode_.height = static_cast<int>(format.fmt.pix.height);
  bytes_per_line_ = format.fmt.pix.bytesperline ? format.fmt.pix.bytesperline
                                                 : static_cast<std::size_t>(mode_.width) * (mode_.fourcc == V4L2_PIX_FMT_YUYV ? 2 : 1);
  if (mode_.fps > 0) {
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe = {1000, static_cast<std::uint32_t>(std::lround(mode_.fps * 1000))};
    if (device_->ioctl(VIDIOC_S_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator > 0)
      mode_.fps = static_cast<double>(parm.parm.capture.timeperframe.denominator) / parm.parm.capture.timeperframe.numerator;
  }
  negotiated_ = true;

  v4l2_requestbuffers request{};
  request.count = 4;
  request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  request.memory = V4L2_MEMORY_MMAP;
  if (const int error = device_->ioctl(VIDIOC_REQBUFS, &request); error != 0)
    return uri_ + ": cannot get streaming buffers: " + (error == EBUSY ? std::string("busy (another program is using the camera)") : errno_text(error));
  if (request.count < 2) return uri_ + ": the driver gave " + std::to_string(request.count) + " buffer(s), at least 2 are needed";
  buffers_.assign(request.count, Buffer{});
  for (std::uint32_t i = 0; i < request.count; ++i) {
    v4l2_buffer b{};
    b.index = i;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (const int error = device_->ioctl(VIDIOC_QUERYBUF, &b); error != 0) return uri_ + ": cannot query a buffer: " + errno_text(error);
    buffers_[i].length = b.length;
    buffers_[i].address = device_->map(b.length, b.m.offset);
    if (!buffers_[i].address) return uri_ + ": cannot map a buffer";
    if (const int error = device_->ioctl(VIDIOC_QBUF, &b); error != 0) return uri_ + ": cannot queue a buffer: " + errno_text(error);
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (const int error = device_->ioctl(VIDIOC_STREAMON, &type); error != 0)
    return uri_ + ": cannot start streaming: " + (error == EBUSY ? std::string("busy (another program is using the camera)") : errno_text(error));
  streaming_ = true;
  last_frame_ = Clock::now();
  if (has_controls_) apply_controls(controls_);  // as they were before an outage
  return {};
}

void V4l2Source::stop_streaming() {
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    device_->ioctl(VIDIOC_STREAMOFF, &type);
  }
  streaming_ = false;
  for (const Buffer& b : buffers_)
    if (b.address) device_->unmap(b.address, b.length);
  buffers_.clear();
  v4l2_requestbuffers none{};
  none.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  none.memory = V4L2_MEMORY_MMAP;
  device_->ioctl(VIDIOC_REQBUFS, &none);  // frees the driver's buffers (fails harmlessly on a vanished device)
  device_->close();
}

std::string V4l2Source::locate_and_start() {
  std::string error;
  if (target_.rfind("/", 0) == 0) {
    error = open_node(target_);
  } else if (device_->open("/dev/v4l/by-id/" + target_) == 0) {
    device_->close();
    error = open_node("/dev/v4l/by-id/" + target_);
  } else {
    error = uri_ + ": no such camera (not a /dev/v4l/by-id name nor a card name)";
    for (const std::string& node : device_->nodes()) {
      if (device_->open(node) != 0) continue;
      v4l2_capability caps{};
      const bool match = device_->ioctl(VIDIOC_QUERYCAP, &caps) == 0 &&
                         text_of(caps.card, sizeof caps.card).find(target_) != std::string::npos;
      device_->close();
      if (match && (error = open_node(node)).empty()) break;
    }
  }
  if (error.empty()) error = start_streaming();
  if (!error.empty()) stop_streaming();
  return error;
}

std::string V4l2Source::open() {
  std::string error = locate_and_start();
  if (error.empty() || !request_.wait) return error;
  // --wait-camera: not there yet; next() keeps looking.
  reconnecting_ = true;
  backoff_.start(true);
  return {};
}

void V4l2Source::close() {
  stop_streaming();
  reconnecting_ = false;
}

void V4l2Source::lose(const std::string&) {
  stop_streaming();
  ++outages_;
  reconnecting_ = true;
  backoff_.start(false);
}

std::string V4l2Source::find_again() {
  // The node it had first, then every other (it may come back as another /dev/videoN).
  if (!node_.empty() && open_node(node_).empty()) return node_;
  for (const std::string& node : device_->nodes())
    if (node != node_ && open_node(node).empty()) return node;
  return {};
}

bool V4l2Source::try_reconnect() {
  if (!backoff_.due()) return false;
  // Waited for from the start: looked up as open() does; lost: found again by its identity.
  const bool back = card_.empty() ? locate_and_start().empty() : !find_again().empty() && start_streaming().empty();
  if (back) {
    reconnecting_ = false;
    return true;
  }
  stop_streaming();
  backoff_.failed();
  return false;
}

bool V4l2Source::convert(const Buffer& buffer, std::size_t used, PixelBuffer& out) {
  const auto* data = static_cast<const std::uint8_t*>(buffer.address);
  switch (mode_.fourcc) {
    case V4L2_PIX_FMT_MJPEG:  // a frame of another size than the mode's is dropped (it would not fit its pool buffer)
      return used > 0 && jpeg_.decode(data, std::min(used, buffer.length), out).empty() && out.width == mode_.width &&
             out.height == mode_.height;
    case V4L2_PIX_FMT_YUYV:
      if (buffer.length < bytes_per_line_ * mode_.height) return false;
      yuyv_to_rgb(data, bytes_per_line_, mode_.width, mode_.height, out);
      return true;
    case V4L2_PIX_FMT_NV12:
      if (buffer.length < bytes_per_line_ * (mode_.height + (mode_.height + 1) / 2)) return false;
      nv12_to_rgb(data, bytes_per_line_, data + bytes_per_line_ * mode_.height, bytes_per_line_, mode_.width, mode_.height, out);
      return true;
    default: return false;
  }
}

NextResult V4l2Source::next(std::chrono::milliseconds timeout) {
  NextResult result;
  result.status = NextStatus::timeout;
  if (reconnecting_ && !try_reconnect()) {
    // The show goes on from the cube; try again later (never longer than asked to wait).
    std::this_thread::sleep_until(backoff_.sleep_until(timeout));
    return result;
  }
  const int ready = device_->wait(static_cast<int>(timeout.count()));
  if (ready < 0) {
    lose("poll: " + errno_text(-ready));
    return result;
  }
  if (ready == 0) {
    if (Clock::now() - last_frame_ > std::chrono::milliseconds(request_.stall_ms)) lose("no frame");
    return result;
  }
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (const int error = device_->ioctl(VIDIOC_DQBUF, &b); error != 0) {
    if (error != EAGAIN) lose("dequeue: " + errno_text(error));  // EIO, ENODEV: the camera is gone or broken
    return result;
  }
  const bool good = b.index < buffers_.size() && !(b.flags & V4L2_BUF_FLAG_ERROR);
  std::shared_ptr<PixelBuffer> pixels = pool_.acquire(mode_.width, mode_.height);
  const bool converted = good && convert(buffers_[b.index], b.bytesused, *pixels);
  // The driver's capture time, where it is on the monotonic clock (the steady clock's, on Linux).
  const std::int64_t stamp = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
                                 ? static_cast<std::int64_t>(b.timestamp.tv_sec) * 1000000000 + b.timestamp.tv_usec * 1000
                                 : 0;
  if (const int error = device_->ioctl(VIDIOC_QBUF, &b); error != 0) {
    lose("queue: " + errno_text(error));
    return result;
  }
  last_frame_ = Clock::now();
  if (!converted) return result;  // a corrupt frame is dropped; the next one comes
  result.status = NextStatus::frame;
  result.frame.index = next_index_++;
  result.frame.width = mode_.width;
  result.frame.height = mode_.height;
  result.frame.capture_time_ns =
      stamp > 0 ? stamp : std::chrono::duration_cast<std::chrono::nanoseconds>(last_frame_.time_since_epoch()).count();
  result.frame.pixels = std::move(pixels);
  return result;
}

bool V4l2Source::set_control(std::uint32_t id, double value, bool fraction) {
  v4l2_queryctrl query{};
  query.id = id;
  if (device_->ioctl(VIDIOC_QUERYCTRL, &query) != 0 || (query.flags & V4L2_CTRL_FLAG_DISABLED)) return false;
  const double wanted =
      fraction ? query.minimum + value * (static_cast<double>(query.maximum) - static_cast<double>(query.minimum)) : value;
  const auto step = std::max(1, query.step);
  const double rounded = query.minimum + std::round((wanted - query.minimum) / step) * step;
  v4l2_control control{id, static_cast<std::int32_t>(std::clamp<double>(rounded, query.minimum, query.maximum))};
  return device_->ioctl(VIDIOC_S_CTRL, &control) == 0;
}

void V4l2Source::apply_controls(const CameraControls& c) {
  controls_ = c;
  has_controls_ = true;
  if (!streaming_) return;  // applied when the camera is (back) up
  // Automatic modes first: a manual value is refused (EBUSY, EACCES) while its automatic one is on.
  set_control(V4L2_CID_EXPOSURE_AUTO, c.auto_exposure ? V4L2_EXPOSURE_APERTURE_PRIORITY : V4L2_EXPOSURE_MANUAL, false);
  set_control(V4L2_CID_AUTO_WHITE_BALANCE, c.auto_white_balance ? 1 : 0, false);
  set_control(V4L2_CID_FOCUS_AUTO, c.auto_focus ? 1 : 0, false);
  if (!c.auto_exposure) {
    set_control(V4L2_CID_EXPOSURE_ABSOLUTE, c.exposure, true);
    set_control(V4L2_CID_GAIN, c.gain, true);
  }
  if (!c.auto_white_balance) set_control(V4L2_CID_WHITE_BALANCE_TEMPERATURE, c.white_balance, false);
  if (!c.auto_focus) set_control(V4L2_CID_FOCUS_ABSOLUTE, c.focus, true);
}

SourceInfo V4l2Source::describe() const {
  SourceInfo info;
  info.uri = uri_;
  info.width = negotiated_ ? mode_.width : request_.width;
  info.height = negotiated_ ? mode_.height : request_.height;
  info.fps = negotiated_ && mode_.fps > 0 ? mode_.fps : request_.fps;
  info.frame_count = -1;
  info.times = FrameTimes::clock;
  return info;
}

std::unique_ptr<FrameSource> make_v4l2_source(const std::string& target, const SourceOptions& options,
                                              std::string& error) {
  if (target.empty()) {
    error = "v4l2: names no camera (v4l2:/dev/video0, v4l2:BY-ID-NAME or v4l2:CARD)";
    return nullptr;
  }
  return std::make_unique<V4l2Source>(target, options.camera, options, make_system_v4l2());
}

}  // namespace cubism::capture

namespace cubism::capture {

std::vector<CameraListing> list_v4l2_cameras(V4l2Device& device) {
  std::vector<CameraListing> cameras;
  for (const std::string& node : device.nodes()) {
    if (device.open(node) != 0) continue;
    v4l2_capability caps{};
    if (device.ioctl(VIDIOC_QUERYCAP, &caps) == 0) {
      const std::uint32_t c = (caps.capabilities & V4L2_CAP_DEVICE_CAPS) ? caps.device_caps : caps.capabilities;
      if ((c & V4L2_CAP_VIDEO_CAPTURE) && (c & V4L2_CAP_STREAMING))
        cameras.push_back({"v4l2:" + node, text_of(caps.card, sizeof caps.card), text_of(caps.bus_info, sizeof caps.bus_info),
                           list_camera_modes(device)});
    }
    device.close();
  }
  return cameras;
}

}  // namespace cubism::capture
