// ShaderLibrary: sources, includes, compile and link, hot reload.
#include "render/shader_library.hpp"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <memory>
#include <sstream>
#include <system_error>

#include "live/log.hpp"

namespace cubism::render {

using live::log_error;
using live::log_info;

namespace {

std::string read_file(const std::filesystem::path& path, bool& found) {
  std::ifstream in(path, std::ios::binary);
  found = static_cast<bool>(in);
  if (!found) return {};
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string first_lines(const std::string& log, std::size_t max_lines) {
  std::string out;
  std::size_t lines = 0, start = 0;
  while (start < log.size() && lines < max_lines) {
    std::size_t end = log.find('\n', start);
    if (end == std::string::npos) end = log.size();
    const std::string line = log.substr(start, end - start);
    if (line.find_first_not_of(" \t\r") != std::string::npos) {
      out += (out.empty() ? "" : " | ") + line;
      ++lines;
    }
    start = end + 1;
  }
  return out;
}

GLuint compile(GLenum kind, const std::string& source, std::string& error) {
  const GLuint shader = glCreateShader(kind);
  const char* text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetShaderInfoLog(shader, length, nullptr, log.data());
    error = first_lines(log, 3);
    glDeleteShader(shader);
    return 0;
  }
  return shader;
}

}  // namespace

ShaderLibrary::ShaderLibrary(std::filesystem::path folder) : folder_(std::move(folder)) {}

ShaderLibrary::~ShaderLibrary() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  if (watcher_.joinable()) watcher_.join();
  for (auto& program : programs_)
    if (program->id_) glDeleteProgram(program->id_);
}

std::string ShaderLibrary::source_of(const std::filesystem::path& folder, const std::string& file, std::string& error,
                                     std::vector<std::string>& files, int depth) {
  if (std::find(files.begin(), files.end(), file) == files.end()) files.push_back(file);
  if (depth > 8) {
    error = file + ": includes nest too deep";
    return {};
  }
  std::string text;
  bool found = false;
  if (!folder.empty()) text = read_file(folder / file, found);
  if (!found) {
    const std::string_view embedded = embedded_shader(file);
    if (embedded.empty()) {
      error = file + ": no such shader";
      return {};
    }
    text = std::string(embedded);
  }
  // Expand `#include "name"` lines.
  std::string out;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    const std::size_t at = line.find("#include");
    if (at != std::string::npos && line.find_first_not_of(" \t") == at) {
      const std::size_t open = line.find('"', at), close = line.rfind('"');
      if (open == std::string::npos || close <= open) {
        error = file + ": malformed #include";
        return {};
      }
      out += source_of(folder, line.substr(open + 1, close - open - 1), error, files, depth + 1);
      if (!error.empty()) return {};
      out += '\n';
    } else {
      out += line + '\n';
    }
  }
  return out;
}

ShaderLibrary::Sources ShaderLibrary::sources_of(const std::filesystem::path& folder, const ShaderProgram& program) {
  Sources sources;
  sources.vertex = source_of(folder, program.vertex_file_, sources.error, sources.files);
  if (sources.error.empty()) sources.fragment = source_of(folder, program.fragment_file_, sources.error, sources.files);
  if (!sources.error.empty()) {
    sources.vertex.clear();
    sources.fragment.clear();
    return sources;
  }
  if (!program.defines_.empty()) {
    // After the #version line, which must come first.
    auto define = [&](std::string& source) {
      const std::size_t line_end = source.find('\n');
      const std::size_t at = source.compare(0, 8, "#version") == 0 && line_end != std::string::npos ? line_end + 1 : 0;
      // #line keeps the compiler's line numbers those of the file, so a
      // mistake reads the same from every variant.
      source.insert(at, program.defines_ + "#line " + std::to_string(at > 0 ? 2 : 1) + "\n");
    };
    define(sources.vertex);
    define(sources.fragment);
  }
  return sources;
}

std::filesystem::file_time_type ShaderLibrary::stamp_of(const std::filesystem::path& folder,
                                                        const std::vector<std::string>& files) {
  auto newest = std::filesystem::file_time_type::min();  // (the clock's epoch lies in the future)
  if (folder.empty()) return newest;
  std::error_code ec;
  for (const std::string& file : files) {
    const auto stamp = std::filesystem::last_write_time(folder / file, ec);
    if (!ec && stamp > newest) newest = stamp;
  }
  return newest;
}

bool ShaderLibrary::build(ShaderProgram& program, const Sources& sources) {
  ++builds_;
  if (!sources.error.empty()) {
    program.error_ = sources.error;
    return false;
  }
  std::string error;
  const GLuint vertex = compile(GL_VERTEX_SHADER, sources.vertex, error);
  if (!vertex) {
    program.error_ = program.vertex_file_ + ": " + error;
    return false;
  }
  const GLuint fragment = compile(GL_FRAGMENT_SHADER, sources.fragment, error);
  if (!fragment) {
    glDeleteShader(vertex);
    program.error_ = program.fragment_file_ + ": " + error;
    return false;
  }
  const GLuint id = glCreateProgram();
  glAttachShader(id, vertex);
  glAttachShader(id, fragment);
  glLinkProgram(id);
  glDeleteShader(vertex);
  glDeleteShader(fragment);
  GLint ok = GL_FALSE;
  glGetProgramiv(id, GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint length = 0;
    glGetProgramiv(id, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetProgramInfoLog(id, length, nullptr, log.data());
    glDeleteProgram(id);
    program.error_ = program.vertex_file_ + " + " + program.fragment_file_ + ": link: " + first_lines(log, 3);
    return false;
  }
  if (program.id_) glDeleteProgram(program.id_);
  program.id_ = id;
  ++program.generation_;
  program.error_.clear();
  return true;
}

ShaderProgram& ShaderLibrary::load(std::string vertex_file, std::string fragment_file,
                                   const std::vector<std::string>& defines) {
  auto program = std::make_unique<ShaderProgram>();
  for (const std::string& name : defines) program->defines_ += "#define " + name + "\n";
  program->vertex_file_ = std::move(vertex_file);
  program->fragment_file_ = std::move(fragment_file);
  Sources sources = sources_of(folder_, *program);
  if (!build(*program, sources)) {
    const std::string folder_error = program->error_;
    log_error("shader " + folder_error);
    if (!folder_.empty() && build(*program, sources_of({}, *program)))
      program->error_ = folder_error;  // embedded fallback, still say why
  }
  if (!folder_.empty()) {  // the watcher compares the folder's files with what they were now
    Watched watched;
    watched.program = programs_.size();
    watched.names.vertex_file_ = program->vertex_file_;
    watched.names.fragment_file_ = program->fragment_file_;
    watched.names.defines_ = program->defines_;
    watched.stamp = stamp_of(folder_, sources.files);
    watched.built_from = std::move(sources);
    std::lock_guard lock(mutex_);
    added_.push_back(std::move(watched));
  }
  programs_.push_back(std::move(program));
  return *programs_.back();
}

void ShaderLibrary::look(std::vector<Watched>& watched, std::vector<Changed>& changed) const {
  for (Watched& w : watched) {
    const auto stamp = stamp_of(folder_, w.built_from.files);
    if (stamp == w.stamp) continue;
    w.stamp = stamp;
    Sources sources = sources_of(folder_, w.names);
    if (sources == w.built_from) continue;  // touched, not changed: nothing to compile
    w.built_from = sources;
    changed.push_back({w.program, std::move(sources)});
  }
}

void ShaderLibrary::watch() {
  std::vector<Watched> watched;  // this thread's own
  std::vector<Changed> changed;
  std::unique_lock lock(mutex_);
  while (!quit_) {
    for (Watched& w : added_) watched.push_back(std::move(w));
    added_.clear();
    lock.unlock();
    look(watched, changed);
    lock.lock();
    if (!changed.empty()) {
      for (Changed& c : changed) changed_.push_back(std::move(c));
      changed.clear();
      changed_ready_.store(true, std::memory_order_release);
    }
    looks_.fetch_add(1, std::memory_order_release);
    wake_.wait_for(lock, std::chrono::milliseconds(250), [&] { return quit_; });
  }
}

bool ShaderLibrary::reload() {
  if (folder_.empty()) return false;
  if (!watcher_.joinable()) watcher_ = std::thread([this] { watch(); });
  if (!changed_ready_.load(std::memory_order_acquire)) return false;
  {
    std::lock_guard lock(mutex_);
    changed_ready_.store(false, std::memory_order_relaxed);
    taken_.swap(changed_);
  }
  bool replaced = false;
  std::vector<std::string> said;  // variants of one file fail alike: log it once
  for (const Changed& change : taken_) {
    ShaderProgram& program = *programs_[change.program];
    if (build(program, change.sources)) {
      log_info("shader reloaded: " + program.vertex_file_ + " + " + program.fragment_file_);
      replaced = true;
    } else if (std::find(said.begin(), said.end(), program.error_) == said.end()) {
      said.push_back(program.error_);
      log_error("shader " + program.error_ + " (keeping the last good program)");
    }
  }
  taken_.clear();  // a change is no steady frame: its texts are freed here
  return replaced;
}

std::vector<std::string> ShaderLibrary::errors() const {
  std::vector<std::string> lines;
  for (const auto& program : programs_)  // variants of one file fail alike: say it once
    if (!program->error_.empty() && std::find(lines.begin(), lines.end(), program->error_) == lines.end())
      lines.push_back(program->error_);
  return lines;
}

}  // namespace cubism::render
