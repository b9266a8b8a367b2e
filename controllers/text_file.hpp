#pragma once
// Whole-file reads and atomic writes for the controllers' text files
// (bindings, presets), the "FILE:LINE:COLUMN: what" form of their errors,
// and what those errors may quote of the input.
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

namespace cubism::controllers {

// How much of a value read from a file a message quotes, and of a path
// (live/echo.hpp's shortened() cuts them).
inline constexpr std::size_t kQuotedValueLimit = 80;
inline constexpr std::size_t kQuotedPathLimit = 240;

// "" and the file's bytes in `out`, or "PATH: cannot be read".
std::string read_text_file(const std::filesystem::path& path, std::string& out);
// Writes `text` to `path` as live::write_output_file does: a file under a
// partial name beside it, moved into place (a reader never sees half a
// file), a symlink's target rather than the link, a device in place.
// Creates the parent folder. "" or one line naming what went wrong.
std::string write_text_file_atomically(const std::filesystem::path& path, std::string_view text);
// "NAME:LINE:COLUMN: what".
std::string error_at(std::string_view name, long line, long column, std::string_view what);

// A library's exception text without its "[json.exception.type_error.302] "
// style prefix, and cut as live::shortened cuts (a parser may quote the input).
std::string library_message(std::string_view what, std::size_t limit = 2 * kQuotedValueLimit);

// "" or one line naming the first table header of TOML `text` that does not
// start with a key (`[[[a]]`, `[=`): toml++ 3.3 asserts on those instead of
// reporting them (fixed upstream after 3.3), so each TOML format asks this
// first. A line inside a multi-line string is not a header; a value's array
// continued on a line of its own that opens with a second bracket
// (`[ [1] ]`) is refused too, which no format of the project writes.
std::string check_toml_headers(std::string_view text, std::string_view name);

// "" when `path` names something that exists; otherwise "no file PATH", or
// "PATH: why" when it cannot even be looked at (a name too long, no
// permission). Never throws.
std::string check_exists(const std::filesystem::path& path);

}  // namespace cubism::controllers
