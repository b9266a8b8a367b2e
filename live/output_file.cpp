// Files the program writes. See output_file.hpp.
#include "live/output_file.hpp"

#include <cerrno>
#include <cstring>
#include <system_error>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "live/echo.hpp"

namespace cubism::live {

namespace {

namespace fs = std::filesystem;

std::string said(const fs::path& path) { return shortened(path.string()); }

// Whether the calling process may write into `folder` (and make names there).
bool can_write_into(const fs::path& folder) {
  return ::access(folder.empty() ? "." : folder.c_str(), W_OK | X_OK) == 0;
}

// `asked` with every symlink along its last component followed, as open()
// would follow them to create a missing target. Empty if the links loop.
fs::path follow_links(const fs::path& asked) {
  fs::path path = asked;
  for (int hops = 0; hops < 40; ++hops) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(path, ec))) return path;
    const fs::path target = fs::read_symlink(path, ec);
    if (ec) return {};
    path = target.is_absolute() ? target : path.parent_path() / target;
  }
  return {};
}

std::string partial_name(const fs::path& final_path, std::string_view suffix, long pid) {
  return final_path.filename().string() + ".partial-" + std::to_string(pid) + std::string(suffix);
}

}  // namespace

std::string resolve_output_file(const fs::path& asked, bool devices, OutputFile& out) {
  out = {};
  if (asked.empty()) return "\"\": an empty file name";
  struct stat st{};
  if (::stat(asked.c_str(), &st) == 0) {  // there already (through any links)
    if (S_ISDIR(st.st_mode)) return said(asked) + ": is a folder, not a file";
    if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
      if (!devices) return said(asked) + ": is a device, not a file";
      if (::access(asked.c_str(), W_OK) != 0) return said(asked) + ": cannot be written: " + std::strerror(errno);
      out.path = asked;  // opened as given: /dev/stdout's links lead to what is no path
      out.in_place = true;
      return {};
    }
    if (!S_ISREG(st.st_mode)) return said(asked) + ": is not a file (a block device or a socket)";
    std::error_code ec;
    const fs::path real = fs::canonical(asked, ec);
    if (ec) return said(asked) + ": " + ec.message();
    if (::access(real.c_str(), W_OK) != 0) return said(asked) + ": cannot be written: " + std::strerror(errno);
    if (!can_write_into(real.parent_path()))
      return said(asked) + ": its folder " + said(real.parent_path()) + " cannot be written";
    out.path = real;
    return {};
  }
  if (errno != ENOENT) return said(asked) + ": " + std::strerror(errno);
  // Not there: made by the write, where a shell would make it (a dangling link's target).
  const fs::path target = follow_links(asked);
  if (target.empty()) return said(asked) + ": its symlinks go round in a loop";
  const fs::path folder = target.parent_path();
  std::error_code ec;
  const fs::file_status folder_status = fs::status(folder.empty() ? fs::path(".") : folder, ec);
  if (!fs::exists(folder_status)) return said(asked) + ": no folder " + said(folder);
  if (!fs::is_directory(folder_status)) return said(asked) + ": " + said(folder) + " is not a folder";
  if (!can_write_into(folder)) return said(asked) + ": its folder " + said(folder) + " cannot be written";
  out.path = target;
  return {};
}

PartialFile::~PartialFile() { discard(); }

std::string PartialFile::create(const fs::path& final_path, std::string_view suffix, bool folder) {
  discard();
  remove_stale_partials(final_path, suffix);
  final_ = final_path;
  folder_ = folder;
  partial_ = final_path.parent_path() / partial_name(final_path, suffix, static_cast<long>(::getpid()));
  for (int attempt = 0; attempt < 2; ++attempt) {
    int fd = -1;
    if (folder) {
      if (::mkdir(partial_.c_str(), 0777) == 0) fd = ::open(partial_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    } else {
      fd = ::open(partial_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    }
    if (fd >= 0) {
      if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {  // someone opened it in the instant since: not ours to keep
        ::close(fd);
        return "cannot lock " + said(partial_) + ": " + std::strerror(errno);
      }
      fd_ = fd;
      return {};
    }
    if (errno != EEXIST) break;
    // Our pid's name, there before us: an earlier process's of the same pid, if nobody holds its lock.
    const int old = ::open(partial_.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (old < 0) break;
    const bool stale = ::flock(old, LOCK_EX | LOCK_NB) == 0;
    std::error_code ec;
    if (stale) fs::remove_all(partial_, ec);
    ::close(old);
    if (!stale) return said(partial_) + ": in use by this process already";
  }
  const std::string error = std::strerror(errno);
  partial_.clear();
  return "cannot make " + said(final_path.parent_path() / partial_name(final_path, suffix, ::getpid())) + ": " + error;
}

std::string PartialFile::commit() {
  if (fd_ < 0 || folder_) return "nothing to move into place";
  std::string error;
  if (::rename(partial_.c_str(), final_.c_str()) != 0)
    error = "cannot move " + said(partial_) + " to " + said(final_) + ": " + std::strerror(errno);
  else
    partial_.clear();
  discard();  // after a failed rename, the partial goes
  return error;
}

void PartialFile::discard() {
  if (fd_ < 0) return;
  std::error_code ec;
  if (!partial_.empty()) fs::remove_all(partial_, ec);  // removed while still locked: no one else may take it
  ::close(fd_);
  fd_ = -1;
  partial_.clear();
}

void PartialFile::release() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  partial_.clear();
}

int remove_stale_partials(const fs::path& final_path, std::string_view suffix) {
  const std::string prefix = final_path.filename().string() + ".partial-";
  const fs::path folder = final_path.parent_path().empty() ? fs::path(".") : final_path.parent_path();
  int removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    if (name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
    const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::stol(digits);
    // A live process of that pid may be making it (it locks just after): kept.
    if (pid <= 0 || ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    const int fd = ::open(it->path().c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {  // nobody writes it (a process in another pid space would hold it)
      std::error_code removing;
      if (fs::remove_all(it->path(), removing) > 0) ++removed;
    }
    ::close(fd);
  }
  return removed;
}

std::string write_output_file(const fs::path& asked, std::string_view contents) {
  OutputFile target;
  if (std::string error = resolve_output_file(asked, true, target); !error.empty()) return error;
  auto write_all = [&](int fd) -> std::string {
    for (std::size_t done = 0; done < contents.size();) {
      const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return "cannot write " + said(asked) + ": " + std::strerror(n < 0 ? errno : ENOSPC);
      done += static_cast<std::size_t>(n);
    }
    return {};
  };
  if (target.in_place) {
    const int fd = ::open(target.path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) return "cannot open " + said(asked) + ": " + std::strerror(errno);
    std::string error = write_all(fd);
    if (::close(fd) != 0 && error.empty()) error = "cannot write " + said(asked) + ": " + std::strerror(errno);
    return error;
  }
  PartialFile partial;
  if (std::string error = partial.create(target.path); !error.empty()) return error;
  if (std::string error = write_all(partial.fd()); !error.empty()) return error;
  if (::fsync(partial.fd()) != 0) return "cannot write " + said(asked) + ": " + std::strerror(errno);
  return partial.commit();
}

}  // namespace cubism::live
