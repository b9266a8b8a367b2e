// A fake of the V4L2 device layer (capture/v4l2_device.hpp) for the camera
// tests: scripted cameras on a bus of /dev/videoN nodes, honest to the
// kernel's documented behaviour where the source depends on it:
// enumerations end with EINVAL, S_FMT picks the nearest size it has (and
// its own format for one it lacks), REQBUFS may give fewer buffers, a
// non-blocking DQBUF with nothing filled is EAGAIN, and once a camera is
// unplugged every call on a handle opened to it is ENODEV.
#pragma once

#include <linux/videodev2.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <turbojpeg.h>

#include "capture/v4l2_device.hpp"
#include "capture/v4l2_source.hpp"

namespace cubism::test {

struct FakeCamera {
  std::string card = "Fake Cam";
  std::string bus = "usb-0000:00:14.0-1";
  std::vector<capture::CameraMode> modes;
  std::string node = "/dev/video0";  // where it is plugged in; "" while unplugged
  std::string by_id = "usb-Fake_Cam-video-index0";  // its /dev/v4l/by-id name
  int open_error = 0;        // EBUSY, EACCES: open fails so
  int fail_at = -1;          // DQBUF of this frame (counted over the camera's life) fails ...
  int failure = EIO;         // ... with this errno (ENODEV also unplugs it)
  int eagain_every = 0;      // every n-th DQBUF says EAGAIN once (0: never)
  bool stalled = false;      // no frame ever becomes ready
  int frames = 0;            // frames delivered so far
  // Picture controls: id -> {minimum, maximum, default}; their values reset to the defaults when unplugged.
  std::map<std::uint32_t, std::array<int, 3>> controls = {
      {V4L2_CID_EXPOSURE_AUTO, {0, 3, 3}},        {V4L2_CID_EXPOSURE_ABSOLUTE, {3, 2047, 250}},
      {V4L2_CID_GAIN, {0, 255, 0}},               {V4L2_CID_AUTO_WHITE_BALANCE, {0, 1, 1}},
      {V4L2_CID_WHITE_BALANCE_TEMPERATURE, {2800, 6500, 4000}}, {V4L2_CID_FOCUS_AUTO, {0, 1, 1}},
      {V4L2_CID_FOCUS_ABSOLUTE, {0, 250, 0}}};
  std::map<std::uint32_t, int> values;  // set so far (absent: the default)
  int value(std::uint32_t id) const {
    const auto v = values.find(id);
    return v != values.end() ? v->second : controls.at(id)[2];
  }
  int generation = 0;        // bumped on every unplug: handles opened before are dead
};

// The level of the grey frame number n (so a test can read the order back).
inline int level_of_frame(int n) { return 40 + (n * 7) % 160; }

class FakeV4l2 final : public capture::V4l2Device {
 public:
  explicit FakeV4l2(std::vector<std::shared_ptr<FakeCamera>> cameras) : cameras_(std::move(cameras)) {}

  int open(const std::string& path) override {
    close();
    for (const auto& camera : cameras_) {
      if (camera->node.empty()) continue;
      if (path != camera->node && path != "/dev/v4l/by-id/" + camera->by_id) continue;
      if (camera->open_error) return camera->open_error;
      camera_ = camera;
      generation_ = camera->generation;
      return 0;
    }
    return ENOENT;
  }
  void close() override {  // as closing the file does: streaming stops, the buffers are freed
    camera_.reset();
    buffers_.clear();
    queued_.clear();
    streaming_ = false;
  }
  int ioctl(unsigned long request, void* argument) override {
    if (!camera_) return EBADF;
    if (gone()) return ENODEV;
    FakeCamera& c = *camera_;
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* caps = static_cast<v4l2_capability*>(argument);
        *caps = {};
        std::strncpy(reinterpret_cast<char*>(caps->card), c.card.c_str(), sizeof caps->card - 1);
        std::strncpy(reinterpret_cast<char*>(caps->bus_info), c.bus.c_str(), sizeof caps->bus_info - 1);
        caps->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        caps->capabilities = caps->device_caps | V4L2_CAP_DEVICE_CAPS;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* f = static_cast<v4l2_fmtdesc*>(argument);
        const std::vector<std::uint32_t> formats = fourccs();
        if (f->index >= formats.size()) return EINVAL;
        f->pixelformat = formats[f->index];
        return 0;
      }
      case VIDIOC_ENUM_FRAMESIZES: {
        auto* s = static_cast<v4l2_frmsizeenum*>(argument);
        std::vector<std::pair<int, int>> sizes;
        for (const auto& m : c.modes)
          if (m.fourcc == s->pixel_format && std::find(sizes.begin(), sizes.end(), std::pair{m.width, m.height}) == sizes.end())
            sizes.emplace_back(m.width, m.height);
        if (s->index >= sizes.size()) return EINVAL;
        s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
        s->discrete = {static_cast<std::uint32_t>(sizes[s->index].first), static_cast<std::uint32_t>(sizes[s->index].second)};
        return 0;
      }
      case VIDIOC_ENUM_FRAMEINTERVALS: {
        auto* i = static_cast<v4l2_frmivalenum*>(argument);
        std::vector<double> rates;
        for (const auto& m : c.modes)
          if (m.fourcc == i->pixel_format && m.width == static_cast<int>(i->width) && m.height == static_cast<int>(i->height))
            rates.push_back(m.fps);
        if (i->index >= rates.size()) return EINVAL;
        i->type = V4L2_FRMIVAL_TYPE_DISCRETE;
        i->discrete = {1000, static_cast<std::uint32_t>(std::lround(rates[i->index] * 1000))};
        return 0;
      }
      case VIDIOC_S_FMT: {
        if (streaming_) return EBUSY;
        auto& pix = static_cast<v4l2_format*>(argument)->fmt.pix;
        const std::vector<std::uint32_t> formats = fourccs();
        if (std::find(formats.begin(), formats.end(), pix.pixelformat) == formats.end()) pix.pixelformat = formats.front();
        const capture::CameraMode* best = nullptr;  // the nearest size it has in that format
        for (const auto& m : c.modes)
          if (m.fourcc == pix.pixelformat &&
              (!best || std::abs(m.width * m.height - static_cast<int>(pix.width * pix.height)) <
                            std::abs(best->width * best->height - static_cast<int>(pix.width * pix.height))))
            best = &m;
        pix.width = static_cast<std::uint32_t>(best->width);
        pix.height = static_cast<std::uint32_t>(best->height);
        pix.bytesperline = pix.pixelformat == V4L2_PIX_FMT_YUYV ? pix.width * 2 : pix.pixelformat == V4L2_PIX_FMT_NV12 ? pix.width : 0;
        pix.sizeimage = pix.width * pix.height * (pix.pixelformat == V4L2_PIX_FMT_YUYV ? 2 : pix.pixelformat == V4L2_PIX_FMT_NV12 ? 1 : 3);
        if (pix.pixelformat == V4L2_PIX_FMT_NV12) pix.sizeimage = pix.width * pix.height * 3 / 2;
        format_ = pix;
        ++formats_set;
        return 0;
      }
      case VIDIOC_S_PARM: return 0;  // keeps the rate asked for
      case VIDIOC_QUERYCTRL: {
        auto* q = static_cast<v4l2_queryctrl*>(argument);
        const auto found = c.controls.find(q->id);
        if (found == c.controls.end()) return EINVAL;
        q->minimum = found->second[0];
        q->maximum = found->second[1];
        q->default_value = found->second[2];
        q->step = 1;
        q->flags = 0;
        return 0;
      }
      case VIDIOC_S_CTRL: {
        auto* control = static_cast<v4l2_control*>(argument);
        const auto found = c.controls.find(control->id);
        if (found == c.controls.end()) return EINVAL;
        if (control->value < found->second[0] || control->value > found->second[1]) return ERANGE;
        // A manual value while its automatic mode is on is refused, as uvcvideo does.
        const bool auto_on = (control->id == V4L2_CID_EXPOSURE_ABSOLUTE || control->id == V4L2_CID_GAIN)
                                 ? c.value(V4L2_CID_EXPOSURE_AUTO) != V4L2_EXPOSURE_MANUAL
                             : control->id == V4L2_CID_WHITE_BALANCE_TEMPERATURE ? c.value(V4L2_CID_AUTO_WHITE_BALANCE) != 0
                             : control->id == V4L2_CID_FOCUS_ABSOLUTE            ? c.value(V4L2_CID_FOCUS_AUTO) != 0
                                                                                 : false;
        if (auto_on) return EACCES;
        c.values[control->id] = control->value;
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(argument);
        if (streaming_ && r->count > 0) return EBUSY;
        r->count = std::min<std::uint32_t>(r->count, 6);
        buffers_.assign(r->count, std::vector<std::uint8_t>(format_.sizeimage));
        queued_.clear();
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(argument);
        if (b->index >= buffers_.size()) return EINVAL;
        b->length = static_cast<std::uint32_t>(buffers_[b->index].size());
        b->m.offset = b->index << 20;
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(argument);
        if (b->index >= buffers_.size()) return EINVAL;
        queued_.push_back(b->index);
        return 0;
      }
      case VIDIOC_DQBUF: {
        auto* b = static_cast<v4l2_buffer*>(argument);
        if (!streaming_ || queued_.empty() || c.stalled) return EAGAIN;
        if (c.eagain_every > 0 && ++dequeues_ % c.eagain_every == 0) return EAGAIN;
        if (c.frames == c.fail_at) {
          c.fail_at = -1;  // once
          if (c.failure == ENODEV) unplug(c);
          return c.failure;
        }
        const std::uint32_t index = queued_.front();
        queued_.pop_front();
        b->index = index;
        b->bytesused = fill(buffers_[index], level_of_frame(c.frames));
        b->timestamp = {1000 + c.frames / 30, (c.frames % 30) * 33333};  // CLOCK_MONOTONIC, as uvcvideo stamps
        b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
        b->sequence = static_cast<std::uint32_t>(c.frames);
        ++c.frames;
        return 0;
      }
      case VIDIOC_STREAMON: streaming_ = true; return 0;
      case VIDIOC_STREAMOFF: streaming_ = false; queued_.clear(); return 0;
      default: return ENOTTY;
    }
  }
  void* map(std::size_t length, std::int64_t offset) override {
    const auto index = static_cast<std::size_t>(offset >> 20);
    return index < buffers_.size() && length <= buffers_[index].size() ? buffers_[index].data() : nullptr;
  }
  void unmap(void*, std::size_t) override {}
  long write(const void*, std::size_t) override { return -EINVAL; }  // a camera takes no frames
  int wait(int) override {
    if (!camera_ || gone()) return -ENODEV;
    return camera_->stalled || queued_.empty() ? 0 : 1;
  }
  std::vector<std::string> nodes() override {
    std::vector<std::string> found;
    for (const auto& camera : cameras_)
      if (!camera->node.empty()) found.push_back(camera->node);
    std::sort(found.begin(), found.end());
    return found;
  }

  static void unplug(FakeCamera& camera) {
    camera.node.clear();
    camera.values.clear();  // a camera plugged in again starts from its defaults
    ++camera.generation;
  }

  int formats_set = 0;  // S_FMT calls: a reconnect re-applies the mode

 private:
  bool gone() const { return camera_->node.empty() || camera_->generation != generation_; }
  std::vector<std::uint32_t> fourccs() const {
    std::vector<std::uint32_t> found;
    for (const auto& m : camera_->modes)
      if (std::find(found.begin(), found.end(), m.fourcc) == found.end()) found.push_back(m.fourcc);
    return found;
  }
  // A grey frame of `level` in the current format; returns the bytes used.
  std::uint32_t fill(std::vector<std::uint8_t>& buffer, int level) {
    const int w = static_cast<int>(format_.width), h = static_cast<int>(format_.height);
    // Limited range Y for the grey `level`: Y = 16 + level * 219 / 255, chroma 128.
    const auto y = static_cast<std::uint8_t>(16 + level * 219 / 255);
    if (format_.pixelformat == V4L2_PIX_FMT_YUYV) {
      for (std::size_t i = 0; i + 3 < buffer.size(); i += 4) {
        buffer[i] = y;
        buffer[i + 1] = 128;
        buffer[i + 2] = y;
        buffer[i + 3] = 128;
      }
      return format_.sizeimage;
    }
    if (format_.pixelformat == V4L2_PIX_FMT_NV12) {
      std::fill(buffer.begin(), buffer.begin() + w * h, y);
      std::fill(buffer.begin() + w * h, buffer.end(), std::uint8_t{128});
      return format_.sizeimage;
    }
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3, static_cast<std::uint8_t>(level));
    tjhandle encoder = tjInitCompress();
    unsigned char* jpeg = nullptr;
    unsigned long size = 0;
    tjCompress2(encoder, rgb.data(), w, w * 3, h, TJPF_RGB, &jpeg, &size, TJSAMP_420, 90, 0);
    const auto used = static_cast<std::uint32_t>(std::min<unsigned long>(size, buffer.size()));
    std::memcpy(buffer.data(), jpeg, used);
    tjFree(jpeg);
    tjDestroy(encoder);
    return used;
  }

  std::vector<std::shared_ptr<FakeCamera>> cameras_;
  std::shared_ptr<FakeCamera> camera_;
  int generation_ = 0;
  v4l2_pix_format format_{};
  std::vector<std::vector<std::uint8_t>> buffers_;
  std::deque<std::uint32_t> queued_;
  bool streaming_ = false;
  int dequeues_ = 0;
};

}  // namespace cubism::test
