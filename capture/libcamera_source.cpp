// The libcamera source: see libcamera_source.hpp.
#include "capture/libcamera_source.hpp"

#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cstdlib>
#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include <libcamera/libcamera.h>

#include "capture/pixel_convert.hpp"
#include "capture/reconnect_backoff.hpp"

namespace cubism::capture {
namespace {

using Clock = std::chrono::steady_clock;

// libcamera allows one camera manager a process: shared, started once.
std::shared_ptr<libcamera::CameraManager> camera_manager(std::string& error) {
  static std::mutex mutex;
  static std::weak_ptr<libcamera::CameraManager> shared;
  std::lock_guard lock(mutex);
  if (auto manager = shared.lock()) return manager;
  // Its own log says only errors (its INFO and WARN lines would bury ours), unless the user set LIBCAMERA_LOG_LEVELS.
  if (!std::getenv("LIBCAMERA_LOG_LEVELS")) {
    setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);  // for the categories libcamera makes later
    for (const char* category : {"Camera", "IPAManager", "CameraManager", "DeviceEnumerator", "Pipeline"})
      libcamera::logSetLevel(category, "ERROR");
  }
  auto manager = std::make_shared<libcamera::CameraManager>();
  if (const int result = manager->start(); result != 0) {
    error = "libcamera: the camera manager did not start (" + std::to_string(result) + ")";
    return nullptr;
  }
  shared = manager;
  return manager;
}

class LibcameraSource final : public FrameSource {
 public:
  LibcameraSource(std::string target, SourceOptions options)
      : target_(std::move(target)), options_(options), backoff_(options.camera) {}
  ~LibcameraSource() override { close(); }

  std::string open() override {
    std::string error = start();
    if (error.empty() || !options_.camera.wait) return error;
    stop();
    lost_ = true;  // --wait-camera: next() keeps looking
    backoff_.start(true);
    return {};
  }

  NextResult next(std::chrono::milliseconds timeout) override {
    NextResult result;
    result.status = NextStatus::timeout;
    if (lost_ && !reconnect()) {
      std::this_thread::sleep_until(backoff_.sleep_until(timeout));
      return result;
    }
    libcamera::Request* request = nullptr;
    {
      std::unique_lock lock(mutex_);
      completed_ready_.wait_for(lock, timeout, [&] { return !completed_.empty(); });
      if (!completed_.empty()) {
        request = completed_.front();
        completed_.pop_front();
      }
    }
    if (!request) {
      if (Clock::now() - last_frame_ > std::chrono::milliseconds(options_.camera.stall_ms)) lose();
      return result;
    }
    if (request->status() == libcamera::Request::RequestCancelled) {
      lose();
      return result;
    }
    libcamera::FrameBuffer* buffer = request->buffers().begin()->second;
    std::shared_ptr<PixelBuffer> pixels = pool_.acquire(width_, height_);
    const bool converted = buffer->metadata().status == libcamera::FrameMetadata::FrameSuccess && convert(*buffer, *pixels);
    const std::int64_t stamp = static_cast<std::int64_t>(buffer->metadata().timestamp);
    request->reuse(libcamera::Request::ReuseBuffers);
    camera_->queueRequest(request);
    last_frame_ = Clock::now();
    if (!converted) return result;
    result.status = NextStatus::frame;
    result.frame.index = next_index_++;
    result.frame.width = width_;
    result.frame.height = height_;
    result.frame.capture_time_ns = stamp > 0 ? stamp : last_frame_.time_since_epoch().count();
    result.frame.pixels = std::move(pixels);
    return result;
  }

  void close() override {
    stop();
    lost_ = false;
  }

  SourceInfo describe() const override {
    SourceInfo info;
    info.uri = "libcamera:" + target_;
    info.width = width_ > 0 ? width_ : options_.camera.width;
    info.height = height_ > 0 ? height_ : options_.camera.height;
    info.fps = options_.camera.fps;
    return info;
  }

  std::int64_t outages() const override { return outages_; }

 private:
  struct Mapped {
    void* address = nullptr;
    std::size_t length = 0;
  };

  std::string start() {
    std::string error;
    manager_ = camera_manager(error);
    if (!manager_) return error;
    const auto cameras = manager_->cameras();
    if (cameras.empty()) return "libcamera:" + target_ + ": no cameras found (libcamera sees none)";
    std::size_t index = 0;
    const auto [end, ec] = std::from_chars(target_.data(), target_.data() + target_.size(), index);
    const bool by_index = ec == std::errc() && end == target_.data() + target_.size();
    if (!id_.empty()) {  // found before: the same camera again, whatever its place in the list now
      camera_ = manager_->get(id_);
      if (!camera_) return "libcamera:" + target_ + ": not there (yet)";
    } else if (by_index) {
      if (index >= cameras.size())
        return "libcamera:" + target_ + ": no such camera (there are " + std::to_string(cameras.size()) + ")";
      camera_ = cameras[index];
    } else {
      camera_ = manager_->get(target_);
      if (!camera_) return "libcamera:" + target_ + ": no such camera";
    }
    id_ = camera_->id();
    if (camera_->acquire() != 0) {
      camera_.reset();
      return "libcamera:" + target_ + ": busy (another program is using the camera)";
    }
    acquired_ = true;
    config_ = camera_->generateConfiguration({libcamera::StreamRole::Viewfinder});
    if (!config_ || config_->empty()) return "libcamera:" + target_ + ": no viewfinder stream";
    libcamera::StreamConfiguration& stream = config_->at(0);
    stream.size = {static_cast<unsigned>(options_.camera.width), static_cast<unsigned>(options_.camera.height)};
    for (const libcamera::PixelFormat& wanted :
         {libcamera::formats::RGB888, libcamera::formats::BGR888, libcamera::formats::YUYV, libcamera::formats::NV12}) {
      const auto& offered = stream.formats().pixelformats();
      if (std::find(offered.begin(), offered.end(), wanted) != offered.end()) {
        stream.pixelFormat = wanted;
        break;
      }
    }
    if (config_->validate() == libcamera::CameraConfiguration::Invalid) return "libcamera:" + target_ + ": no usable configuration";
    const libcamera::PixelFormat format = stream.pixelFormat;
    if (format != libcamera::formats::RGB888 && format != libcamera::formats::BGR888 && format != libcamera::formats::YUYV &&
        format != libcamera::formats::NV12)
      return "libcamera:" + target_ + ": offers none of RGB888, BGR888, YUYV, NV12 (it gives " + format.toString() + ")";
    if (camera_->configure(config_.get()) != 0) return "libcamera:" + target_ + ": the camera refused its configuration";
    format_ = format;
    width_ = static_cast<int>(stream.size.width);
    height_ = static_cast<int>(stream.size.height);
    stride_ = stream.stride;
    stream_ = stream.stream();
    allocator_ = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
    if (allocator_->allocate(stream_) < 0) return "libcamera:" + target_ + ": cannot allocate buffers";
    for (const auto& buffer : allocator_->buffers(stream_)) {
      std::unique_ptr<libcamera::Request> request = camera_->createRequest();
      if (!request || request->addBuffer(stream_, buffer.get()) != 0) return "libcamera:" + target_ + ": cannot make a request";
      for (const libcamera::FrameBuffer::Plane& plane : buffer->planes()) {
        void* address = ::mmap(nullptr, plane.offset + plane.length, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
        if (address == MAP_FAILED) return "libcamera:" + target_ + ": cannot map a buffer";
        mapped_[&plane] = {address, plane.offset + plane.length};
      }
      requests_.push_back(std::move(request));
    }
    camera_->requestCompleted.connect(this, &LibcameraSource::completed);
    if (camera_->start() != 0) return "libcamera:" + target_ + ": cannot start the camera";
    started_ = true;
    for (const auto& request : requests_) camera_->queueRequest(request.get());
    last_frame_ = Clock::now();
    return {};
  }

  // In libcamera's order: stop, free the requests, buffers and allocator, then release the camera.
  void stop() {
    if (camera_) {
      if (started_) camera_->stop();
      camera_->requestCompleted.disconnect(this);
    }
    started_ = false;
    {
      std::lock_guard lock(mutex_);
      completed_.clear();
    }
    requests_.clear();
    for (auto& [plane, m] : mapped_) ::munmap(m.address, m.length);
    mapped_.clear();
    allocator_.reset();
    config_.reset();
    if (camera_ && acquired_) camera_->release();
    acquired_ = false;
    camera_.reset();
  }

  // libcamera's thread: a request came back.
  void completed(libcamera::Request* request) {
    {
      std::lock_guard lock(mutex_);
      completed_.push_back(request);
    }
    completed_ready_.notify_one();
  }

  void lose() {
    stop();
    ++outages_;
    lost_ = true;
    backoff_.start(false);
  }

  bool reconnect() {
    if (!backoff_.due()) return false;
    if (start().empty()) {
      lost_ = false;
      return true;
    }
    stop();
    backoff_.failed();
    return false;
  }

  const std::uint8_t* plane_data(const libcamera::FrameBuffer& buffer, std::size_t i) const {
    const libcamera::FrameBuffer::Plane& plane = buffer.planes()[i];
    const auto found = mapped_.find(&plane);
    return found == mapped_.end() ? nullptr : static_cast<const std::uint8_t*>(found->second.address) + plane.offset;
  }

  bool convert(const libcamera::FrameBuffer& buffer, PixelBuffer& out) {
    const std::uint8_t* data = plane_data(buffer, 0);
    if (!data) return false;
    if (format_ == libcamera::formats::YUYV) {
      yuyv_to_rgb(data, stride_, width_, height_, out);
    } else if (format_ == libcamera::formats::NV12) {
      const std::uint8_t* uv = buffer.planes().size() > 1 ? plane_data(buffer, 1) : data + stride_ * height_;
      if (!uv) return false;
      nv12_to_rgb(data, stride_, uv, stride_, width_, height_, out);
    } else {
      // libcamera's RGB888 is B, G, R in memory (DRM order); BGR888 is R, G, B.
      const bool swap = format_ == libcamera::formats::RGB888;
      for (int y = 0; y < height_; ++y) {
        const std::uint8_t* in = data + static_cast<std::size_t>(y) * stride_;
        std::uint8_t* o = out.pixel(0, y);
        for (int x = 0; x < width_; ++x, in += 3, o += 3) {
          o[0] = swap ? in[2] : in[0];
          o[1] = in[1];
          o[2] = swap ? in[0] : in[2];
        }
      }
    }
    return true;
  }

  std::string target_, id_;
  SourceOptions options_;
  std::shared_ptr<libcamera::CameraManager> manager_;
  std::shared_ptr<libcamera::Camera> camera_;
  std::unique_ptr<libcamera::CameraConfiguration> config_;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
  libcamera::Stream* stream_ = nullptr;
  std::vector<std::unique_ptr<libcamera::Request>> requests_;
  std::map<const libcamera::FrameBuffer::Plane*, Mapped> mapped_;
  libcamera::PixelFormat format_;
  int width_ = 0, height_ = 0;
  std::size_t stride_ = 0;
  bool acquired_ = false, started_ = false, lost_ = false;
  std::mutex mutex_;
  std::condition_variable completed_ready_;
  std::deque<libcamera::Request*> completed_;
  Clock::time_point last_frame_{};
  ReconnectBackoff backoff_;
  std::atomic<std::int64_t> outages_{0};  // read by other threads (stats)
  std::int64_t next_index_ = 0;
  FramePool pool_{6};
};

}  // namespace

std::unique_ptr<FrameSource> make_libcamera_source(const std::string& target, const SourceOptions& options,
                                                   std::string& error) {
  if (target.empty()) {
    error = "libcamera: names no camera (libcamera:0 for the first, or libcamera:ID)";
    return nullptr;
  }
  return std::make_unique<LibcameraSource>(target, options);
}

std::vector<std::string> list_libcamera_cameras(std::string& error) {
  std::vector<std::string> lines;
  auto manager = camera_manager(error);
  if (!manager) return lines;
  const auto cameras = manager->cameras();
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    std::string line = std::to_string(i) + ": " + cameras[i]->id();
    if (auto config = cameras[i]->generateConfiguration({libcamera::StreamRole::Viewfinder}); config && !config->empty()) {
      const libcamera::StreamConfiguration& stream = config->at(0);
      line += ' ';
      line += stream.size.toString();
      for (const libcamera::PixelFormat& f : stream.formats().pixelformats()) {
        line += ' ';
        line += f.toString();
      }
    }
    lines.push_back(line);
  }
  return lines;
}

}  // namespace cubism::capture
