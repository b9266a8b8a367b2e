// The benchmarks' command lines, through CLI11: `--help` lists the options,
// a bad one is said with a pointer to --help.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "app/session.hpp"

namespace cubism::bench {

// --size WxH (each 16..8192) into `size`, whose value before parsing is the default.
inline CLI::Option* add_size_option(CLI::App& app, std::string& size) {
  return app.add_option("--size", size, "the output size, WxH")
      ->capture_default_str()
      ->check([](const std::string& text) {
        int width = 0, height = 0;
        return app::parse_size(text, width, height) ? std::string() : "expected WxH, each 16..8192";
      });
}

}  // namespace cubism::bench
