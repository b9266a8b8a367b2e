// What a message echoes of what it was given (a value, a path, a name):
// cut to a sane length and kept on one line. Every message that quotes
// input goes through here, so a 10 MB argument is never said in full. It
// lives in capture, the lowest layer, so that every layer quotes alike;
// live/echo.hpp names the same functions for live and the layers above it.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace cubism::capture {

// `text` with its control characters written as \n, \t or \xHH, so that
// it stays one line; nothing is cut (for text whose parts are cut already).
inline std::string escaped(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '\n') out += "\\n";
    else if (c == '\t') out += "\\t";
    else if (byte < 0x20 || byte == 0x7F) {
      char code[8];
      std::snprintf(code, sizeof code, "\\x%02X", byte);
      out += code;
    } else {
      out += c;
    }
  }
  return out;
}

// `value` at most `limit` bytes, cut at a UTF-8 character's start with
// "..." after, and escaped(). Bytes that are not UTF-8 are kept: a message
// names what it got.
inline std::string shortened(std::string_view value, std::size_t limit = 80) {
  const bool cut = value.size() > limit;
  if (cut) {
    std::size_t end = limit;
    while (end > 0 && (static_cast<unsigned char>(value[end]) & 0xC0) == 0x80) --end;  // not inside a character
    value = value.substr(0, end);
  }
  std::string text = escaped(value);
  if (cut) text += "...";
  return text;
}

// `value` shortened, in double quotes.
inline std::string quoted(std::string_view value, std::size_t limit = 80) {
  // Appended, not `"\"" + text`: GCC 12 warns falsely (-Wrestrict) on that insert.
  std::string text = "\"";
  text += shortened(value, limit);
  text += '"';
  return text;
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

}  // namespace cubism::capture
