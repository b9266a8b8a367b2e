#include "controllers/text_file.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>
#include <system_error>

#include "live/output_file.hpp"

namespace cubism::controllers {

std::string read_text_file(const std::filesystem::path& path, std::string& out) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return excerpt(path.string(), kQuotedPathLimit) + ": cannot be read";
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
  // One line whatever `what` quotes (toml++ names the character it saw, a newline too): control characters escaped.
  std::string text = std::string(name) + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
  for (const char c : what) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\x%02x", byte);
      text += escaped;
    } else {
      text += c;
    }
  }
  return text;
}

std::string excerpt(std::string_view text, std::size_t limit) {
  const bool cut = text.size() > limit;
  std::size_t end = cut ? limit : text.size();
  // Back off continuation bytes (10xxxxxx) so a multi-byte character is kept whole or left out.
  if (cut)
    while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xc0) == 0x80) --end;
  std::string out(text.substr(0, end));
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  if (cut) out += "...";
  return out;
}

std::string library_message(std::string_view what, std::size_t limit) {
  if (!what.empty() && what.front() == '[') {
    const std::size_t close = what.find("] ");
    if (close != std::string_view::npos) what.remove_prefix(close + 2);
  }
  return excerpt(what, limit);
}

std::string check_exists(const std::filesystem::path& path) {
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (std::filesystem::exists(status)) return "";
  const std::string shown = excerpt(path.string(), kQuotedPathLimit);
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
