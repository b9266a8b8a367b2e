// The final picture from the layers' pictures: each layer a crossfade of
// its outgoing and incoming style while a style switch lasts, layer b
// blended over layer a by the crossfader (live::MixSettings), a held
// picture fading out after a freeze's release, then the post controls and
// the master fader. One full-frame pass (shaders/compose.frag); every
// picture is a RenderTarget of the output's size. GL thread only.
#pragma once

#include <cstdint>

#include "live/mix.hpp"
#include "render/render_target.hpp"
#include "render/shader_library.hpp"

namespace cubism::render {

struct ComposeInputs {
  const RenderTarget* a = nullptr;            // required
  const RenderTarget* a_outgoing = nullptr;   // while layer a switches style
  float a_weight = 1.0f;                      // the incoming style's share
  const RenderTarget* b = nullptr;            // layer b, if shown
  const RenderTarget* b_outgoing = nullptr;
  float b_weight = 1.0f;
  const RenderTarget* held = nullptr;         // the picture a freeze held, while its release fades
  float held_weight = 0.0f;
  live::MixSettings mix;
};

class Compositor {
 public:
  explicit Compositor(ShaderLibrary& shaders);
  ~Compositor();
  Compositor(const Compositor&) = delete;
  Compositor& operator=(const Compositor&) = delete;

  void compose(const ComposeInputs& inputs, RenderTarget& out);
  // The fast path of the normal blend with nothing else to do (no switch,
  // no held picture, post controls at rest): `out` already holds layer a;
  // lays `b` over it at `crossfade` by fixed-function blending, one texture
  // read a pixel instead of two and no picture for layer a.
  void lay_over(const RenderTarget& b, float crossfade, RenderTarget& out);

  // --alpha: the pictures' alpha (premultiplied, as the renderer leaves it)
  // is carried through the mix, the blend modes and the post controls
  // (shaders/compose.frag says how); off (the default), the picture is opaque.
  void set_alpha(bool alpha) { alpha_ = alpha; }
  bool alpha() const { return alpha_; }

 private:
  ShaderProgram& program_;
  ShaderProgram& over_program_;
  std::uint64_t over_generation_ = 0;
  GLint over_b_ = -1, over_alpha_ = -1;
  std::uint64_t generation_ = 0;
  GLint a_ = -1, a_outgoing_ = -1, b_ = -1, b_outgoing_ = -1, held_ = -1;
  GLint has_ = -1, weights_ = -1, blend_ = -1, post_ = -1, post_values_ = -1, alpha_location_ = -1;
  bool alpha_ = false;
  GLuint empty_vao_ = 0;
};

}  // namespace cubism::render
