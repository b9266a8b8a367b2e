// GLSL programs built from the files in shaders/: embedded in the binary at
// build time, or read from a folder and rebuilt when a file there changes.
// A program that fails to build keeps the last good one; the compiler's
// message is kept for the screen and the log. GL thread only, but for the
// folder's watcher: a thread of the library's own that reads the files and
// hands the GL thread only sources that actually changed, to compile.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "render/gl.hpp"

namespace cubism::render {

// The text of an embedded shader file by name ("sprite.vert"), empty if none.
std::string_view embedded_shader(std::string_view name);

class ShaderProgram {
 public:
  GLuint id() const { return id_; }
  // Increments each time a new program replaces the old: re-query uniforms then.
  std::uint64_t generation() const { return generation_; }
  const std::string& error() const { return error_; }
  const std::string& vertex_file() const { return vertex_file_; }
  const std::string& fragment_file() const { return fragment_file_; }

 private:
  friend class ShaderLibrary;
  std::string vertex_file_, fragment_file_;
  GLuint id_ = 0;
  std::uint64_t generation_ = 0;
  std::string error_;
  std::string defines_;  // "#define NAME\n" lines put after #version in both sources
};

class ShaderLibrary {
 public:
  // `folder` empty: embedded shaders only. Otherwise files there override the
  // embedded ones of the same name, and reload() watches them.
  explicit ShaderLibrary(std::filesystem::path folder = {});
  ~ShaderLibrary();  // stops the watcher, then deletes the programs
  ShaderLibrary(const ShaderLibrary&) = delete;
  ShaderLibrary& operator=(const ShaderLibrary&) = delete;

  // Builds a program from two files; `#include "name.glsl"` lines are
  // replaced by that file, and each of `defines` is #defined in both (one
  // file, variants of it: the same files may be loaded with other defines). Returns a handle that stays valid for the
  // library's life. If the folder's version fails to build on first load,
  // the embedded version is used and the error is kept.
  ShaderProgram& load(std::string vertex_file, std::string fragment_file, const std::vector<std::string>& defines = {});

  // Between frames: rebuilds the programs whose sources the watcher found
  // changed in the folder since they were last built (a file touched but
  // not changed is not rebuilt). The first call starts the watcher; a call
  // with nothing changed allocates nothing. Returns true if any program was replaced.
  bool reload();
  // Counts the watcher's completed looks at the folder: a look that began
  // after an edit ended when this has grown by two (tests wait for that).
  std::uint64_t looks() const { return looks_.load(std::memory_order_acquire); }

  // One line per distinct failure of a program's latest build, e.g. "sprite.frag: 0:12(3): error: ...".
  std::vector<std::string> errors() const;
  // Counts build attempts, so a caller can tell when errors() may have changed without calling it.
  std::uint64_t builds() const { return builds_; }

 private:
  // A program's two texts, includes expanded and defines put in, or why not.
  struct Sources {
    std::string vertex, fragment, error;
    std::vector<std::string> files;  // the files and includes read, to watch
    bool operator==(const Sources&) const = default;
  };
  // From `folder` (empty: the embedded files only), each file missing there from the embedded ones. Any thread.
  static Sources sources_of(const std::filesystem::path& folder, const ShaderProgram& program);
  static std::string source_of(const std::filesystem::path& folder, const std::string& file, std::string& error,
                               std::vector<std::string>& files, int depth = 0);
  static std::filesystem::file_time_type stamp_of(const std::filesystem::path& folder,
                                                  const std::vector<std::string>& files);
  // Compiles and links; on success replaces program.id_, else leaves it and sets error_.
  bool build(ShaderProgram& program, const Sources& sources);

  // What the watcher knows of a program: what it was last built from.
  struct Watched {
    std::size_t program = 0;  // in programs_
    ShaderProgram names;      // its files and defines only (no GL object)
    Sources built_from;
    std::filesystem::file_time_type stamp{};  // newest modification time of built_from.files
  };
  struct Changed {
    std::size_t program = 0;
    Sources sources;
  };
  void watch();  // the watcher thread
  void look(std::vector<Watched>& watched, std::vector<Changed>& changed) const;

  std::filesystem::path folder_;  // set once
  std::vector<std::unique_ptr<ShaderProgram>> programs_;
  std::uint64_t builds_ = 0;

  std::thread watcher_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool quit_ = false;                        // under mutex_
  std::vector<Watched> added_;               // under mutex_: loaded since the watcher's last look
  std::vector<Changed> changed_;             // under mutex_: for the GL thread
  std::atomic<bool> changed_ready_{false};   // changed_ is not empty
  std::atomic<std::uint64_t> looks_{0};
  std::vector<Changed> taken_;               // the GL thread's
};

}  // namespace cubism::render
