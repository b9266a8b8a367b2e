#include "controllers/text_file.hpp"

#include <fstream>
#include <sstream>
#include <system_error>

#include "live/echo.hpp"
#include "live/output_file.hpp"

namespace cubism::controllers {

std::string read_text_file(const std::filesystem::path& path, std::string& out) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return live::shortened(path.string(), kQuotedPathLimit) + ": cannot be read";
  std::stringstream buffer;
  buffer << file.rdbuf();
  out = buffer.str();
  return "";
}

std::string write_text_file_atomically(const std::filesystem::path& path, std::string_view text) {
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);  // said by the write if it failed
  return live::write_output_file(path, text);
}

std::string error_at(std::string_view name, long line, long column, std::string_view what) {
  // One line whatever `what` quotes (toml++ names the character it saw, a newline too).
  return std::string(name) + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + live::escaped(what);
}

std::string library_message(std::string_view what, std::size_t limit) {
  if (!what.empty() && what.front() == '[') {
    const std::size_t close = what.find("] ");
    if (close != std::string_view::npos) what.remove_prefix(close + 2);
  }
  return live::shortened(what, limit);
}

std::string check_exists(const std::filesystem::path& path) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (std::filesystem::exists(status)) return "";
  const std::string shown = live::shortened(path.string(), kQuotedPathLimit);
  if (!ec || ec == std::errc::no_such_file_or_directory || ec == std::errc::not_a_directory) return "no file " + shown;
  return shown + ": " + ec.message();
}

std::string check_toml_headers(std::string_view text, std::string_view name) {
  const auto is_key_start = [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '"' || c == '\'';
  };
  bool in_multiline_string = false;
  long line = 0;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    const std::string_view row = text.substr(start, end - start);
    ++line;
    std::size_t at = row.find_first_not_of(" \t");
    if (!in_multiline_string && at != std::string_view::npos && row[at] == '[') {
      const std::size_t open = at;
      std::size_t key = open + 1;
      if (key < row.size() && row[key] == '[') ++key;  // an array of tables
      key = row.find_first_not_of(" \t", key);
      if (key == std::string_view::npos || !is_key_start(row[key]))
        return error_at(name, line, static_cast<long>(open) + 1, "a table header must start with a key");
    }
    for (const std::string_view quotes : {std::string_view("\"\"\""), std::string_view("'''")})
      for (std::size_t q = row.find(quotes); q != std::string_view::npos; q = row.find(quotes, q + 3))
        in_multiline_string = !in_multiline_string;
    if (end == text.size()) break;
    start = end + 1;
  }
  return "";
}

}  // namespace cubism::controllers
