// The textures styles name by live::Pattern: brush images for the atlas
// material and second textures to multiply in, generated procedurally at
// start-up (deterministic) into one 2D texture array. GL thread only.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "render/gl.hpp"

namespace cubism::render {

class PatternLibrary {
 public:
  static constexpr int kSize = 256;
  static constexpr int kLayers = 11;  // live::Pattern soft_brush .. user_brush

  PatternLibrary();
  ~PatternLibrary();
  PatternLibrary(const PatternLibrary&) = delete;
  PatternLibrary& operator=(const PatternLibrary&) = delete;

  GLuint texture() const { return texture_; }

  // Loads a brush image into the user_brush layer: grey (its luminance) and
  // alpha (its alpha channel; an image without one is its own alpha, dark on
  // clear), scaled to kSize, the stroke along x. "" or one line naming the file and what is wrong.
  std::string load_user_brush(const std::string& path);

  // The RGBA8 pixels of one layer, as generated (for tests and docs).
  static std::vector<std::uint8_t> generate(int layer);

 private:
  GLuint texture_ = 0;
};

}  // namespace cubism::render
