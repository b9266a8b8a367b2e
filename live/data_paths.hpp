// Where the data shipped with the program lies: the bundled recordings
// (recordings/*.mp4, the shard sets recordings/*.json) and the shipped
// presets (presets/*.toml), installed under PREFIX/share/cubism/. An
// installed program finds them relative to itself, so a prefix can be moved
// (or unpacked anywhere) and still works; it never reads the source tree.
#pragma once

#include <filesystem>
#include <vector>

namespace cubism::live {

// The running program's path (/proc/self/exe, symbolic links resolved);
// empty when it cannot be read.
std::filesystem::path running_program();

// The places a shipped file or folder `name` (relative to share/cubism:
// "recordings", "presets", "recordings/street-640x480.mp4") is looked for,
// first first:
//   1. beside the program: PROGRAM's folder/../share/cubism/NAME (the
//      install layout's bin -> share path, whatever the prefix is now);
//   2. only when the program lies in the build tree it was built in (the
//      build folder's cubism, its tests and benchmarks): the source folder's
//      NAME (the repository's recordings/, presets/);
//   3. DIR/cubism/NAME for each DIR of $XDG_DATA_DIRS (unset or empty:
//      /usr/local/share:/usr/share; relative entries are ignored, as the
//      XDG base directory specification says).
// `program`: the running program's path (empty: running_program()).
std::vector<std::filesystem::path> data_search(const std::filesystem::path& name,
                                               const std::filesystem::path& program = {});

// The first place of data_search(name, program) that exists (a file or a
// folder); empty when none does.
std::filesystem::path find_data(const std::filesystem::path& name, const std::filesystem::path& program = {});

}  // namespace cubism::live
