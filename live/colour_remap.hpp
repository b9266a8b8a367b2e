// Colour remaps the styles share, on 0..255 RGB.
#pragma once

#include <glm/common.hpp>
#include <glm/vec3.hpp>

namespace cubism::live {

// Saturation about the luma: 0 grey, 1 as it is, above 1 more vivid.
inline glm::vec3 saturate(glm::vec3 c, float amount) {
  const float luma = 0.299f * c.r + 0.587f * c.g + 0.114f * c.b;
  return glm::clamp(glm::vec3(luma) + amount * (c - glm::vec3(luma)), glm::vec3(0.0f), glm::vec3(255.0f));
}

}  // namespace cubism::live
