#include "audio/wav_recorder.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "capture/recording_target.hpp"

namespace cubism::audio {

namespace {

// The header: RIFF, "fmt " (18 bytes: IEEE float, mono, cbSize 0), "fact" (the sample count), "data".
constexpr long kRiffSizeAt = 4, kFactSamplesAt = 46, kDataSizeAt = 54;
constexpr std::uint32_t kHeaderBytes = 58;
constexpr std::uint64_t kMostDataBytes = (0xFFFFFFFFull - (kHeaderBytes - 8)) / 4 * 4;

void put_u16(unsigned char* at, std::uint16_t v) {
  at[0] = static_cast<unsigned char>(v & 0xff);
  at[1] = static_cast<unsigned char>(v >> 8);
}
void put_u32(unsigned char* at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) at[i] = static_cast<unsigned char>((v >> (8 * i)) & 0xff);
}

// Little-endian IEEE float bytes (this runs on little-endian machines; the swap keeps it right elsewhere).
void put_f32(unsigned char* at, float x) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &x, 4);
  put_u32(at, bits);
}

}  // namespace

WavRecorder::WavRecorder(std::size_t ring_blocks) : ring_(std::max<std::size_t>(2, ring_blocks)) {}

WavRecorder::~WavRecorder() { abort(); }

std::string WavRecorder::resolve(const std::filesystem::path& path, std::filesystem::path& final_path,
                                 std::filesystem::path& partial) {
  const std::string name = path.string();
  if (std::string why = capture::recording_target(path, final_path); !why.empty()) return why;
  partial = final_path;
  partial += ".partial.wav";
  std::error_code ec;
  if (std::filesystem::exists(std::filesystem::symlink_status(partial, ec)))
    return name + ": " + partial.string() +
           " is in the way (a recording in progress, or what an interrupted one left: it plays; move it away)";
  return "";
}

std::string WavRecorder::check(const std::filesystem::path& path) {
  std::filesystem::path final_path, partial;
  return resolve(path, final_path, partial);
}

std::string WavRecorder::open(const std::filesystem::path& path, int sample_rate) {
  if (open_) return path.string() + ": already recording to " + path_.string();
  const std::string name = path.string();
  if (!(sample_rate >= 1 && sample_rate <= 768000))
    return name + ": sample rate " + std::to_string(sample_rate) + " cannot be recorded (1..768000)";
  std::error_code ec;
  std::filesystem::path final_path, partial;
  if (std::string error = resolve(path, final_path, partial); !error.empty()) return error;
  if (final_path.has_parent_path()) std::filesystem::create_directories(final_path.parent_path(), ec);
  // Created here, exclusively: a partial already there is not ours to replace.
  const int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno == EEXIST)
      return name + ": " + partial.string() +
             " is in the way (a recording in progress, or what an interrupted one left: it plays; move it away)";
    return name + ": cannot create " + partial.string() + ": " + std::strerror(errno);
  }
  std::FILE* file = ::fdopen(fd, "wb");
  if (!file) {
    ::close(fd);
    std::filesystem::remove(partial, ec);
    return name + ": cannot open " + partial.string() + ": " + std::strerror(errno);
  }
  unsigned char header[kHeaderBytes] = {};
  std::memcpy(header, "RIFF", 4);
  put_u32(header + kRiffSizeAt, kHeaderBytes - 8);
  std::memcpy(header + 8, "WAVEfmt ", 8);
  put_u32(header + 16, 18);
  put_u16(header + 20, 3);  // WAVE_FORMAT_IEEE_FLOAT
  put_u16(header + 22, 1);  // mono
  put_u32(header + 24, static_cast<std::uint32_t>(sample_rate));
  put_u32(header + 28, static_cast<std::uint32_t>(sample_rate) * 4);
  put_u16(header + 32, 4);   // block align
  put_u16(header + 34, 32);  // bits
  put_u16(header + 36, 0);   // cbSize
  std::memcpy(header + 38, "fact", 4);
  put_u32(header + 42, 4);
  put_u32(header + kFactSamplesAt, 0);
  std::memcpy(header + 50, "data", 4);
  put_u32(header + kDataSizeAt, 0);
  if (std::fwrite(header, 1, kHeaderBytes, file) != kHeaderBytes || std::fflush(file) != 0) {
    const std::string why = std::strerror(errno);
    std::fclose(file);
    std::filesystem::remove(partial, ec);
    return name + ": cannot write " + partial.string() + ": " + why;
  }
  // The ring is empty here: the writer of an earlier recording drained it, and no producer runs.
  Block stale;
  while (ring_.pop(stale)) {
  }
  pending_silence_ = 0;
  path_ = path;
  final_ = final_path;
  partial_ = partial;
  file_ = file;
  rate_ = sample_rate;
  data_samples_ = 0;
  full_ = false;
  written_ = 0;
  dropped_ = 0;
  failed_ = false;
  error_.clear();
  open_ = true;
  running_ = true;
  writer_ = std::thread([this] { run_writer(); });
  return {};
}

void WavRecorder::push(const float* samples, std::uint32_t count) {
  if (!open_ || count == 0) return;
  count = std::min<std::uint32_t>(count, AudioAnalysis::kHop);
  // The copy is made into a local block: SpscRing::push copies it into its slot (no allocation).
  Block block;
  block.silence_before = pending_silence_;
  block.count = count;
  std::copy(samples, samples + count, block.samples.begin());
  if (ring_.push(block)) {
    pending_silence_ = 0;
  } else {
    pending_silence_ += count;
    dropped_.fetch_add(count, std::memory_order_relaxed);
  }
}

std::string WavRecorder::error() const {
  return failed_.load(std::memory_order_acquire) ? error_ : std::string();
}

bool WavRecorder::write_samples(const float* samples, std::uint64_t count) {
  unsigned char bytes[AudioAnalysis::kHop * 4];
  while (count > 0) {
    if (full_ || (data_samples_ + 1) * 4 > kMostDataBytes) {
      full_ = true;
      dropped_.fetch_add(count, std::memory_order_relaxed);
      return true;
    }
    const std::uint64_t room = kMostDataBytes / 4 - data_samples_;
    const std::uint64_t n = std::min<std::uint64_t>({count, room, AudioAnalysis::kHop});
    for (std::uint64_t i = 0; i < n; ++i) put_f32(bytes + 4 * i, samples ? samples[i] : 0.0f);
    if (std::fwrite(bytes, 4, n, file_) != n) return false;
    data_samples_ += n;
    written_.fetch_add(n, std::memory_order_relaxed);
    count -= n;
    if (samples) samples += n;
  }
  return true;
}

bool WavRecorder::write_silence(std::uint64_t count) { return write_samples(nullptr, count); }

bool WavRecorder::drain() {
  Block block;
  while (ring_.pop(block)) {
    if (!write_silence(block.silence_before) || !write_samples(block.samples.data(), block.count)) return false;
  }
  return true;
}

bool WavRecorder::fix_header() {
  const auto data_bytes = static_cast<std::uint32_t>(data_samples_ * 4);
  unsigned char word[4];
  auto put_at = [&](long at, std::uint32_t v) {
    put_u32(word, v);
    return std::fseek(file_, at, SEEK_SET) == 0 && std::fwrite(word, 1, 4, file_) == 4;
  };
  const bool ok = std::fflush(file_) == 0 && put_at(kRiffSizeAt, kHeaderBytes - 8 + data_bytes) &&
                  put_at(kFactSamplesAt, static_cast<std::uint32_t>(data_samples_)) && put_at(kDataSizeAt, data_bytes) &&
                  std::fseek(file_, 0, SEEK_END) == 0 && std::fflush(file_) == 0;
  return ok;
}

void WavRecorder::run_writer() {
  using Clock = std::chrono::steady_clock;
  Clock::time_point next_header = Clock::now() + std::chrono::seconds(1);
  auto fail = [&](const char* what) {
    error_ = "audio recording " + path_.string() + ": " + what + " " + partial_.string() + ": " + std::strerror(errno) +
             "; what was written is left there";
    failed_.store(true, std::memory_order_release);
  };
  for (;;) {
    const bool last = !running_.load(std::memory_order_acquire);  // the producer stopped before this drain
    if (!drain()) return fail("cannot write");
    if (last) break;
    if (Clock::now() >= next_header) {
      if (!fix_header()) return fail("cannot update");
      next_header = Clock::now() + std::chrono::seconds(1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // What the producer dropped after its last block that fitted: silence, the file keeps the sound's length.
  if (!write_silence(pending_silence_)) return fail("cannot write");
  pending_silence_ = 0;
  if (!fix_header()) return fail("cannot update");
}

void WavRecorder::stop_writer() {
  running_.store(false, std::memory_order_release);
  if (writer_.joinable()) writer_.join();
}

std::string WavRecorder::finish() {
  if (!open_) return "audio recording: not open";
  stop_writer();
  open_ = false;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (failed_.load(std::memory_order_acquire)) return error_;
  if (!closed)
    return "audio recording " + path_.string() + ": cannot close " + partial_.string() + ": " + std::strerror(errno);
  std::error_code ec;
  std::filesystem::rename(partial_, final_, ec);
  if (ec) return "audio recording " + path_.string() + ": cannot move " + partial_.string() + " into place: " + ec.message();
  return {};
}

void WavRecorder::abort() {
  if (!open_) return;
  stop_writer();
  open_ = false;
  std::fclose(file_);
  file_ = nullptr;
  std::error_code ec;
  std::filesystem::remove(partial_, ec);
}

}  // namespace cubism::audio
