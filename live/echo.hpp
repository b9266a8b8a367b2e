// What a message echoes of what it was given (a value, a path, a name):
// cut to a sane length and kept on one line. Every message that quotes
// input goes through here, so a 10 MB argument is never said in full.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace cubism::live {

// `value` at most `limit` bytes, cut at a UTF-8 character's start with
// "..." after; control characters written as \n, \t or \xHH.
inline std::string shortened(std::string_view value, std::size_t limit = 80) {
  bool cut = false;
  if (value.size() > limit) {
    std::size_t end = limit;
    while (end > 0 && (static_cast<unsigned char>(value[end]) & 0xC0) == 0x80) --end;  // not inside a character
    value = value.substr(0, end);
    cut = true;
  }
  std::string text;
  text.reserve(value.size() + 3);
  for (const char c : value) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '\n') text += "\\n";
    else if (c == '\t') text += "\\t";
    else if (byte < 0x20 || byte == 0x7F) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\x%02X", byte);
      text += escaped;
    } else {
      text += c;
    }
  }
  if (cut) text += "...";
  return text;
}

// `value` shortened, in double quotes.
inline std::string quoted(std::string_view value, std::size_t limit = 80) {
  return "\"" + shortened(value, limit) + "\"";
}

// A whole message from elsewhere (a library's, one built from many parts)
// made fit to print as one line: every run of more than `limit` bytes
// without a space cut, line breaks and control characters escaped.
inline std::string one_line(std::string_view message, std::size_t limit = 80) {
  std::string text;
  std::size_t start = 0;
  while (start < message.size()) {
    std::size_t space = message.find(' ', start);
    if (space == std::string_view::npos) space = message.size();
    text += shortened(message.substr(start, space - start), limit);
    if (space < message.size()) text += ' ';
    start = space + 1;
  }
  return text;
}

}  // namespace cubism::live
