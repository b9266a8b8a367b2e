// Where a recording goes (the input recording, live's sound recording): the
// path named, or a symlink's target through links to links, never the link
// itself; something there that is not a regular file is refused.
#pragma once

#include <filesystem>
#include <string>

namespace cubism::capture {

// Sets `target` to where `path`'s recording goes. "" or one line naming
// `path` and what is wrong (a link that cannot be followed, a folder or a
// device in the way).
std::string recording_target(const std::filesystem::path& path, std::filesystem::path& target);

}  // namespace cubism::capture
