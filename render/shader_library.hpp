// GLSL programs built from the files in shaders/: embedded in the binary at
// build time, or read from a folder and rebuilt when a file there changes.
// A program that fails to build keeps the last good one; the compiler's
// message is kept for the screen and the log. GL thread only.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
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
  std::vector<std::string> files_;  // its files and their includes, as found in the folder
  std::filesystem::file_time_type stamp_{};  // newest modification time of those files
};

class ShaderLibrary {
 public:
  // `folder` empty: embedded shaders only. Otherwise files there override the
  // embedded ones of the same name, and reload() watches them.
  explicit ShaderLibrary(std::filesystem::path folder = {});
  ~ShaderLibrary();
  ShaderLibrary(const ShaderLibrary&) = delete;
  ShaderLibrary& operator=(const ShaderLibrary&) = delete;

  // Builds a program from two files; `#include "name.glsl"` lines are
  // replaced by that file, and each of `defines` is #defined in both (one
  // file, variants of it: the same files may be loaded with other defines). Returns a handle that stays valid for the
  // library's life. If the folder's version fails to build on first load,
  // the embedded version is used and the error is kept.
  ShaderProgram& load(std::string vertex_file, std::string fragment_file, const std::vector<std::string>& defines = {});

  // Rebuilds programs whose files changed in the folder since they were last
  // built. Returns true if any program was replaced.
  bool reload();

  // One line per distinct failure of a program's latest build, e.g. "sprite.frag: 0:12(3): error: ...".
  std::vector<std::string> errors() const;
  // Counts build attempts, so a caller can tell when errors() may have changed without calling it.
  std::uint64_t builds() const { return builds_; }

 private:
  // The text of `file` with its includes expanded; every file read is added to `files`.
  std::string source_of(const std::string& file, std::string& error, std::vector<std::string>& files,
                        int depth = 0) const;
  std::filesystem::file_time_type stamp_of(const ShaderProgram& program) const;
  // Compiles and links; on success replaces program.id_, else leaves it and sets error_.
  bool build(ShaderProgram& program, bool from_folder);

  std::filesystem::path folder_;
  std::vector<std::unique_ptr<ShaderProgram>> programs_;
  std::uint64_t builds_ = 0;
};

}  // namespace cubism::render
