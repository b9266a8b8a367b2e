// Files the program writes (render's --out, --stats, ...): found as a
// shell's `>` finds them, checked before the work starts, written under a
// partial name beside the final one and moved into place at the end.
//
// Contracts:
// - A symlink writes its target (the partial is made in the target's
//   folder, and renamed over the target, never over the link).
// - A character device or a pipe is written in place (where devices are
//   allowed) or refused; it is never renamed over.
// - A folder, a block device or a socket is refused; so is a file that
//   cannot be written, or a missing or unwritable folder.
// - A partial is named FINAL.partial-PID[SUFFIX] and held under an
//   exclusive flock for as long as it is being written. A later run removes
//   the partials of the same final name whose lock nobody holds and whose
//   process is gone; a running run's partial is never touched.
// Files only: used by render (outputs) and app (stats); no GL, no styles.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace cubism::live {

// Where the bytes of a file asked for go.
struct OutputFile {
  std::filesystem::path path;  // the file asked for, its symlinks followed
  bool in_place = false;       // a device or a pipe: written where it is, never renamed over
};

// Finds where `asked` writes and checks that it can be written. `devices`:
// a character device or a pipe is written in place; without, refused.
// Returns "" or one line naming what is wrong (the path cut to a sane length).
std::string resolve_output_file(const std::filesystem::path& asked, bool devices, OutputFile& out);

// A file or folder being written under the name FINAL.partial-PID[SUFFIX]
// in FINAL's folder, locked (flock) while this object holds it.
class PartialFile {
 public:
  PartialFile() = default;
  ~PartialFile();  // discards a partial not committed
  PartialFile(const PartialFile&) = delete;
  PartialFile& operator=(const PartialFile&) = delete;

  // Removes the stale partials of `final_path` (remove_stale_partials),
  // then makes this process's own: an empty file, or (`folder`) an empty
  // folder. Returns "" or one line.
  std::string create(const std::filesystem::path& final_path, std::string_view suffix = "", bool folder = false);
  const std::filesystem::path& path() const { return partial_; }
  bool is_open() const { return fd_ >= 0; }
  // The partial file's descriptor (a file partial only); -1 when none.
  int fd() const { return folder_ ? -1 : fd_; }

  // A file partial: renamed over the final name, then let go. "" or one line.
  std::string commit();
  // Removes the partial (a folder with what it holds) and lets it go.
  void discard();
  // Lets go of a folder partial already emptied and removed by its user.
  void release();

 private:
  std::filesystem::path final_, partial_;
  int fd_ = -1;
  bool folder_ = false;
};

// Removes the partials FINAL.partial-PID[SUFFIX] beside `final_path` whose
// lock nobody holds and whose process PID is gone. Returns how many went.
int remove_stale_partials(const std::filesystem::path& final_path, std::string_view suffix = "");

// Writes `contents` to `asked` (resolved as resolve_output_file does, a
// device allowed): a file through a partial moved into place, a device in
// place. "" or one line naming what failed.
std::string write_output_file(const std::filesystem::path& asked, std::string_view contents);

}  // namespace cubism::live
