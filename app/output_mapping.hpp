// A show's output mapping (`--mapping FILE`, render/mapping.hpp): read
// before the GL context (a broken file is bad input, in one line), drawn
// as the last pass before the outputs, and, live, read again when the file
// changes: a broken edit is said in one line and the last good mapping
// stays. GL thread only, but for open().
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>

#include "app/failure.hpp"
#include "app/pipeline.hpp"
#include "live/log.hpp"
#include "render/mapping.hpp"
#include "render/mapping_pass.hpp"

namespace cubism::app {

class OutputMapping {
 public:
  // `file` empty: no mapping (apply() hands the picture through).
  Failure open(const std::string& file) {
    file_ = file;
    path_ = file;  // made once: last_write_time of a string would make a path (allocate) every look
    if (file_.empty()) return {};
    render::Mapping read;
    if (std::string error = render::read_mapping(file_, read); !error.empty())
      return Failure::bad_input("--mapping " + error);
    mapping_ = std::move(read);
    std::error_code ignored;
    written_ = std::filesystem::last_write_time(file_, ignored);
    return {};
  }

  // GL thread, once the GL tools are made: the pass at the picture's size.
  void attach(GpuTools& tools, int width, int height) {
    if (!mapping_) return;
    pass_ = std::make_unique<render::MappingPass>(tools.shaders, width, height);
    pass_->set_mapping(*mapping_);
    identity_ = mapping_->identity();
  }

  // The picture the outputs take: `picture` through the mapping, or itself.
  // A file that maps nothing (the identity) costs no pass.
  render::RenderTarget& apply(render::RenderTarget& picture) { return mapped() ? pass_->apply(picture) : picture; }
  // What the last apply() gave (the mapped picture, or `picture` itself).
  render::RenderTarget& shown(render::RenderTarget& picture) { return mapped() ? pass_->target() : picture; }
  bool mapped() const { return pass_ && !identity_; }

  // Live, a few times a second: the file read again if its time changed.
  // Nothing is allocated while it stays as it is.
  void reload_if_changed() {
    if (!pass_) return;
    std::error_code error;
    const std::filesystem::file_time_type written = std::filesystem::last_write_time(path_, error);
    if (error || written == written_) return;
    written_ = written;
    render::Mapping read;
    if (std::string failed = render::read_mapping(file_, read); !failed.empty()) {
      live::log_error("--mapping " + failed + " (the last good mapping stays)");
      return;
    }
    pass_->set_mapping(read);
    identity_ = read.identity();
    live::log_info("--mapping " + file_ + ": read again");
  }

 private:
  std::string file_;
  std::filesystem::path path_;
  std::optional<render::Mapping> mapping_;
  std::filesystem::file_time_type written_{};
  std::unique_ptr<render::MappingPass> pass_;
  bool identity_ = false;
};

}  // namespace cubism::app
