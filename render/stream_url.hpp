// The stream URLs `--stream-out` (and an installation's `[output] stream`)
// take, checked without opening anything: no FFmpeg, no GL, so a config
// reader can say what is wrong before the show.
#pragma once

#include <string>

namespace cubism::render {

// "" when `url` is a stream URL StreamOutput sends to (srt://, udp://, rtp://
// with a host and a port 1..65535), else one line naming what is wrong.
std::string check_stream_url(const std::string& url);

}  // namespace cubism::render
