#pragma once
// Whole-file reads and atomic writes for the controllers' text files
// (bindings, presets), and the "FILE:LINE:COLUMN: what" form of their errors.
#include <filesystem>
#include <string>
#include <string_view>

namespace cubism::controllers {

// "" and the file's bytes in `out`, or "PATH: cannot be read".
std::string read_text_file(const std::filesystem::path& path, std::string& out);
// Writes beside `path` under a partial name, then renames it into place, so a
// reader never sees half a file. Creates the parent folder. "" or what went wrong.
std::string write_text_file_atomically(const std::filesystem::path& path, std::string_view text);
// "NAME:LINE:COLUMN: what".
std::string error_at(std::string_view name, long line, long column, std::string_view what);

}  // namespace cubism::controllers
