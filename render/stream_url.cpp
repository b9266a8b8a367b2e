// check_stream_url: see stream_url.hpp.
#include "render/stream_url.hpp"

#include <string_view>

namespace cubism::render {

std::string check_stream_url(const std::string& url) {
  const std::string_view text(url);
  const std::size_t scheme_end = text.find("://");
  const std::string_view scheme = scheme_end == std::string_view::npos ? std::string_view() : text.substr(0, scheme_end);
  if (scheme != "srt" && scheme != "udp" && scheme != "rtp")
    return "--stream-out \"" + url + "\": expected srt://HOST:PORT?mode=listener|caller, udp://HOST:PORT or rtp://HOST:PORT";
  const std::string_view rest = text.substr(scheme_end + 3);
  const std::string_view authority = rest.substr(0, rest.find_first_of("/?"));
  const std::size_t colon = authority.rfind(':');
  if (colon == std::string_view::npos || colon + 1 == authority.size())
    return "--stream-out \"" + url + "\": no port (expected " + std::string(scheme) + "://HOST:PORT)";
  const std::string_view port = authority.substr(colon + 1);
  if (port.size() > 5) return "--stream-out \"" + url + "\": the port is not 1..65535";
  long number = 0;
  for (char c : port) {
    if (c < '0' || c > '9') return "--stream-out \"" + url + "\": the port is not a number";
    number = number * 10 + (c - '0');
  }
  if (number < 1 || number > 65535) return "--stream-out \"" + url + "\": the port is not 1..65535";
  return {};
}

}  // namespace cubism::render
