// The shipped data's search (data_paths.hpp). The build defines, for this
// file only (cmake/packaging.cmake): CUBISM_DATA_RELATIVE, the install
// layout's path from the program's folder to share/cubism ("../share/cubism");
// CUBISM_BUILD_TREE and CUBISM_SOURCE_TREE, the folders it was built in and
// from.
#include "live/data_paths.hpp"

#include <cstdlib>
#include <string>
#include <system_error>

#if !defined(CUBISM_DATA_RELATIVE) || !defined(CUBISM_BUILD_TREE) || !defined(CUBISM_SOURCE_TREE)
#error "CUBISM_DATA_RELATIVE, CUBISM_BUILD_TREE and CUBISM_SOURCE_TREE must be defined (cmake/packaging.cmake)"
#endif

namespace cubism::live {
namespace {

// Whether `path` is `folder` or lies under it (both made absolute and
// normal first; symbolic links resolved where the paths exist).
bool lies_under(const std::filesystem::path& path, const std::filesystem::path& folder) {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::weakly_canonical(path, ec);
  if (ec) return false;
  const std::filesystem::path f = std::filesystem::weakly_canonical(folder, ec);
  if (ec || f.empty()) return false;
  auto pi = p.begin();
  for (auto fi = f.begin(); fi != f.end(); ++fi, ++pi) {
    if (fi->empty()) continue;  // a trailing separator
    if (pi == p.end() || *pi != *fi) return false;
  }
  return true;
}

}  // namespace

std::filesystem::path running_program() {
  std::error_code ec;
  std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : self;
}

std::vector<std::filesystem::path> data_search(const std::filesystem::path& name,
                                               const std::filesystem::path& program) {
  std::vector<std::filesystem::path> places;
  const std::filesystem::path self = program.empty() ? running_program() : program;
  if (!self.empty()) {
    places.push_back((self.parent_path() / CUBISM_DATA_RELATIVE / name).lexically_normal());
    if (lies_under(self, CUBISM_BUILD_TREE)) places.push_back(std::filesystem::path(CUBISM_SOURCE_TREE) / name);
  }
  const char* dirs = std::getenv("XDG_DATA_DIRS");
  const std::string list = dirs && *dirs ? dirs : "/usr/local/share:/usr/share";
  for (std::size_t start = 0; start <= list.size();) {
    std::size_t end = list.find(':', start);
    if (end == std::string::npos) end = list.size();
    const std::filesystem::path dir = list.substr(start, end - start);
    if (dir.is_absolute()) places.push_back((dir / "cubism" / name).lexically_normal());
    start = end + 1;
  }
  return places;
}

std::filesystem::path find_data(const std::filesystem::path& name, const std::filesystem::path& program) {
  for (const std::filesystem::path& place : data_search(name, program)) {
    std::error_code ec;
    if (std::filesystem::exists(place, ec)) return place;
  }
  return {};
}

}  // namespace cubism::live
