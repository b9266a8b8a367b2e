#include "capture/recording_target.hpp"

#include <system_error>

namespace cubism::capture {

std::string recording_target(const std::filesystem::path& path, std::filesystem::path& target) {
  const std::string name = path.string();
  std::error_code ec;
  target = path;
  for (int hops = 0; std::filesystem::is_symlink(std::filesystem::symlink_status(target, ec)); ++hops) {
    const std::filesystem::path link = std::filesystem::read_symlink(target, ec);
    if (ec || hops == 40) return name + ": cannot follow the link" + (ec ? ": " + ec.message() : std::string());
    target = link.is_absolute() ? link : target.parent_path() / link;
  }
  const std::filesystem::file_status there = std::filesystem::status(target, ec);
  if (std::filesystem::exists(there) && !std::filesystem::is_regular_file(there))
    return name + ": " + target.string() + " is there and is not a regular file";
  return "";
}

}  // namespace cubism::capture
