// A show's output mapping (`--mapping FILE`, an installation's [output]
// mapping; render/mapping.hpp): read before the GL context (a broken file
// is bad input, in one line), drawn as the last pass before the outputs,
// and, live and in installations, read again when the file changes: a
// watcher thread reads and parses it (render/mapping_watch.hpp), the frame
// loop takes the result at a frame boundary; a broken edit is said in one
// line and the last good mapping stays. GL thread only, but for open().
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <utility>

#include "app/failure.hpp"
#include "app/pipeline.hpp"
#include "render/gl.hpp"
#include "render/mapping.hpp"
#include "render/mapping_pass.hpp"
#include "render/mapping_watch.hpp"

namespace cubism::app {

class OutputMapping {
 public:
  // `file` empty: no mapping (apply() hands the picture through). `what`
  // names it in messages: the option, or an installation's key.
  Failure open(const std::string& file, const std::string& what = "--mapping") {
    file_ = file;
    what_ = what;
    if (file_.empty()) return {};
    render::Mapping read;
    if (std::string error = render::read_mapping(file_, read); !error.empty())
      return Failure::bad_input(what_ + " " + error);
    mapping_ = std::move(read);
    std::error_code ignored;
    written_ = std::filesystem::last_write_time(file_, ignored);
    return {};
  }

  // GL thread, once the GL tools are made: the pass at the picture's size,
  // warmed up (llvmpipe compiles the program at its first draw: 0.1-0.6 s
  // that would otherwise fall on the first mapped frame). `watch`: the file
  // is watched for changes (live, installations; render reads it once).
  void attach(GpuTools& tools, int width, int height, bool watch = true) {
    if (!mapping_) return;
    pass_ = std::make_unique<render::MappingPass>(tools.shaders, width, height);
    pass_->set_mapping(*mapping_);
    identity_ = mapping_->identity();
    render::RenderTarget scratch(16, 16);
    scratch.clear();
    pass_->apply(scratch);
    glFinish();
    if (watch) watch_ = std::make_unique<render::MappingWatch>(file_, what_, written_, pass_->tessellation());
  }

  // The picture the outputs take: `picture` through the mapping, or itself.
  // A file that maps nothing (the identity) costs no pass.
  render::RenderTarget& apply(render::RenderTarget& picture) { return mapped() ? pass_->apply(picture) : picture; }
  // What the last apply() gave (the mapped picture, or `picture` itself).
  render::RenderTarget& shown(render::RenderTarget& picture) { return mapped() ? pass_->target() : picture; }
  bool mapped() const { return pass_ && !identity_; }

  // At a frame boundary (any frame; live does it a few times a second):
  // the mapping the watcher read since, if it read one. One atomic load,
  // nothing allocated, while the file stays as it is.
  void reload_if_changed() {
    if (!watch_) return;
    std::unique_ptr<render::PreparedMapping> fresh = watch_->take();
    if (!fresh) return;
    pass_->set_mapping(fresh->mapping, fresh->grid);
    identity_ = fresh->mapping.identity();
    reloaded_ = true;
    watch_->retire(std::move(fresh));  // freed on the watcher's thread
  }
  // True once after reload_if_changed() took a mapping read again (the editor follows it).
  bool take_reloaded() { return std::exchange(reloaded_, false); }

  // The mapping in force (null without a file), its file, the pass's size.
  const render::Mapping* current() const { return pass_ ? &pass_->mapping() : nullptr; }
  const std::string& file() const { return file_; }
  int width() const { return pass_ ? pass_->target().width() : 0; }
  int height() const { return pass_ ? pass_->target().height() : 0; }
  // The mapping editor's change, at once (GL thread; it allocates: an edit, not a steady frame).
  void set(const render::Mapping& mapping) {
    if (!pass_) return;
    pass_->set_mapping(mapping);
    identity_ = mapping.identity();
  }
  // The watcher's completed looks at the file (0 without one).
  std::uint64_t looks() const { return watch_ ? watch_->looks() : 0; }

 private:
  std::string file_, what_;
  std::optional<render::Mapping> mapping_;
  std::filesystem::file_time_type written_{};
  std::unique_ptr<render::MappingPass> pass_;
  std::unique_ptr<render::MappingWatch> watch_;  // after pass_: stopped first
  bool identity_ = false, reloaded_ = false;
};

}  // namespace cubism::app
