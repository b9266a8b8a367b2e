// Renderer: batch to GPU buffers, one indexed draw per run of sprites.
#include "render/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include <string>

#include <glm/glm.hpp>

#include "live/style.hpp"

namespace cubism::render {

namespace {

// Counter-clockwise on screen, in y-down coordinates (as in the shaders).
glm::vec2 screen_rotate(glm::vec2 v, float angle) {
  const float c = std::cos(angle), s = std::sin(angle);
  return {c * v.x + s * v.y, -s * v.x + c * v.y};
}

float since_oldest(double source_time, const FrameRing& ring) {
  return static_cast<float>(source_time - static_cast<double>(ring.oldest()));
}

// Uploads `bytes` into `buffer`, growing (never shrinking) its storage.
void stream(GLuint buffer, const void* data, std::size_t bytes, std::size_t& capacity) {
  glBindBuffer(GL_ARRAY_BUFFER, buffer);
  if (bytes > capacity) {
    capacity = std::max(bytes, capacity * 2);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(capacity), nullptr, GL_STREAM_DRAW);
  } else {
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(capacity), nullptr, GL_STREAM_DRAW);  // orphan
  }
  if (bytes > 0) glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(bytes), data);
}

}  // namespace

Renderer::Renderer(ShaderLibrary& shaders)
    : sprite_programs_{&shaders.load("sprite.vert", "sprite.frag"),
                       &shaders.load("sprite.vert", "sprite.frag", {"WITH_OVERLAY"}),
                       &shaders.load("sprite.vert", "sprite_video.frag"), &shaders.load("sprite.vert", "sprite_distance.frag")},
      polygon_programs_{&shaders.load("polygon.vert", "polygon.frag"),
                        &shaders.load("polygon.vert", "polygon.frag", {"VIDEO_ONLY"}),
                        &shaders.load("polygon.vert", "polygon.frag", {"VIDEO_ONLY", "WITH_OVERLAY"}),
                        &shaders.load("polygon.vert", "polygon.frag", {"VIDEO_ONLY", "WITH_OVERLAY", "WITH_BLUR"})},
      shaders_(shaders) {
  for (const live::StyleEntry& entry : live::style_catalog())
    for (const live::PassProgram* pass : entry.passes) pass_program(*pass);
  glGenVertexArrays(1, &empty_vao_);
  glGenVertexArrays(1, &sprite_vao_);
  glGenBuffers(1, &sprite_buffer_);
  glGenBuffers(1, &sprite_index_buffer_);
  glGenVertexArrays(1, &polygon_vao_);
  glGenBuffers(1, &polygon_buffer_);
  glGenFramebuffers(1, &background_framebuffer_);

  glBindVertexArray(polygon_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, polygon_buffer_);
  const auto stride = static_cast<GLsizei>(sizeof(PolygonVertex));
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, position_uv)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, colour)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, local_time)));
  glEnableVertexAttribArray(3);
  glVertexAttribIPointer(3, 2, GL_INT, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, kind)));
  glEnableVertexAttribArray(4);
  glVertexAttribPointer(4, 1, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<void*>(offsetof(PolygonVertex, blur)));
  glBindVertexArray(0);
}

Renderer::~Renderer() {
  glDeleteBuffers(1, &sprite_buffer_);
  glDeleteBuffers(1, &sprite_index_buffer_);
  glDeleteVertexArrays(1, &sprite_vao_);
  glDeleteBuffers(1, &polygon_buffer_);
  glDeleteVertexArrays(1, &polygon_vao_);
  glDeleteFramebuffers(1, &background_framebuffer_);
  glDeleteVertexArrays(1, &empty_vao_);
}

void Renderer::refresh_uniforms(const ShaderProgram& program, Uniforms& uniforms) {
  if (uniforms.generation == program.generation()) return;
  const GLuint id = program.id();
  uniforms.generation = program.generation();
  uniforms.frames = glGetUniformLocation(id, "u_frames");
  uniforms.patterns = glGetUniformLocation(id, "u_patterns");
  uniforms.ring_layers = glGetUniformLocation(id, "u_ring_layers");
  uniforms.ring_base = glGetUniformLocation(id, "u_ring_base");
  uniforms.ring_span = glGetUniformLocation(id, "u_ring_span");
  uniforms.output_size = glGetUniformLocation(id, "u_output_size");
  uniforms.input_size = glGetUniformLocation(id, "u_input_size");
  uniforms.pattern_size = glGetUniformLocation(id, "u_pattern_size");
  uniforms.depth = glGetUniformLocation(id, "u_depth");
  uniforms.time = glGetUniformLocation(id, "u_time");
  uniforms.pass = glGetUniformLocation(id, "u_pass");
}

void Renderer::set_common_uniforms(const Uniforms& uniforms, const FrameRing& ring, const RenderTarget& target) {
  glUniform1i(uniforms.frames, 0);
  glUniform1i(uniforms.patterns, 1);
  glUniform1i(uniforms.ring_layers, std::max(1, ring.layers()));
  glUniform1i(uniforms.ring_base, ring.layers() > 0 ? ring.layer_of(ring.oldest()) : 0);
  glUniform1f(uniforms.ring_span, static_cast<float>(std::max<std::int64_t>(0, ring.newest() - ring.oldest())));
  glUniform2f(uniforms.output_size, static_cast<float>(target.width()), static_cast<float>(target.height()));
  glUniform2f(uniforms.input_size, static_cast<float>(std::max(1, ring.width())),
              static_cast<float>(std::max(1, ring.height())));
  glUniform1f(uniforms.pattern_size, static_cast<float>(PatternLibrary::kSize));
}

Renderer::PolygonProgram Renderer::program_for(const live::Polygon& polygon) {
  if (polygon.material != live::Material::video) return any_polygons;
  if (polygon.blur > 0.0f) return video_blur_polygons;
  return polygon.overlay == live::Pattern::none ? video_polygons : video_overlay_polygons;
}

Renderer::SpriteProgram Renderer::program_for(const live::Sprite& sprite) {
  switch (sprite.material) {
    case live::Material::video: return video_sprites;
    case live::Material::distance_field: return distance_sprites;
    case live::Material::flat:
    case live::Material::atlas: break;
  }
  return sprite.overlay == live::Pattern::none ? brush_sprites : brush_overlay_sprites;
}

void Renderer::use_sprite_program(SpriteProgram which, const FrameRing& ring, const RenderTarget& target) {
  refresh_uniforms(*sprite_programs_[which], sprite_uniforms_[which]);
  glUseProgram(sprite_programs_[which]->id());
  set_common_uniforms(sprite_uniforms_[which], ring, target);
}

bool Renderer::blit_background(const live::SliceBatch& batch, const FrameRing& ring, const RenderTarget& target) {
  const double whole = std::round(batch.background_time);
  if (std::abs(batch.background_time - whole) > 1e-4 || ring.newest() < ring.oldest()) return false;
  const std::int64_t n = std::clamp(static_cast<std::int64_t>(whole), ring.oldest(), ring.newest());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, background_framebuffer_);
  glFramebufferTextureLayer(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, ring.texture(), 0, ring.layer_of(n));
  const bool same_size = ring.width() == target.width() && ring.height() == target.height();
  // Flipped: frame row 0 is the top of the output, the last row of a GL framebuffer.
  glBlitFramebuffer(0, 0, ring.width(), ring.height(), 0, target.height(), target.width(), 0, GL_COLOR_BUFFER_BIT,
                    same_size ? GL_NEAREST : GL_LINEAR);
  target.bind();
  return true;
}

void Renderer::add_sprite(const live::Sprite& s, const FrameRing& ring) {
  SpriteVertex g;
  g.centre_size[0] = s.centre.x;
  g.centre_size[1] = s.centre.y;
  g.centre_size[2] = s.size.x;
  g.centre_size[3] = s.size.y;
  g.angles[0] = s.angle;
  g.angles[1] = s.texture.angle;
  g.angles[2] = since_oldest(s.source_time, ring);
  g.angles[3] = s.distance_z;
  g.colour[0] = s.colour.r;
  g.colour[1] = s.colour.g;
  g.colour[2] = s.colour.b;
  g.colour[3] = s.colour.a;
  g.texture[0] = s.texture.centre.x;
  g.texture[1] = s.texture.centre.y;
  g.texture[2] = s.texture.size.x;
  g.texture[3] = s.texture.size.y;
  g.kind[0] = static_cast<std::int32_t>(s.material);
  g.kind[1] = static_cast<std::int32_t>(s.material == live::Material::atlas ? s.atlas : live::Pattern::none);
  g.kind[2] = static_cast<std::int32_t>(s.overlay);
  g.overlay_strength = s.overlay_strength;
  for (std::int32_t corner = 0; corner < 4; ++corner) {
    g.kind[3] = corner;
    sprite_vertices_.push_back(g);
  }
}

void Renderer::add_polygon(const live::SliceBatch& batch, const live::Polygon& polygon, const FrameRing& ring,
                           double time_shift, const RenderTarget& target) {
  if (polygon.vertex_count < 3 ||
      static_cast<std::size_t>(polygon.first_vertex) + polygon.vertex_count > batch.polygon_vertices.size())
    return;
  const glm::vec2* v = batch.polygon_vertices.data() + polygon.first_vertex;
  glm::vec2 low = v[0], high = v[0];
  for (std::uint32_t i = 1; i < polygon.vertex_count; ++i) {
    low = glm::min(low, v[i]);
    high = glm::max(high, v[i]);
  }
  const glm::vec2 extent = glm::max(high - low, glm::vec2(1e-6f));
  const glm::vec2 output_px(static_cast<float>(target.width()), static_cast<float>(target.height()));
  const float time = since_oldest(polygon.source_time + time_shift, ring);
  auto emit = [&](glm::vec2 p) {
    PolygonVertex& g = polygon_vertices_.emplace_back();
    const glm::vec2 uv = polygon.texture.centre +
                         screen_rotate((p - polygon.anchor) * output_px, polygon.texture.angle) / output_px *
                             polygon.texture.size;
    const glm::vec2 local = (p - low) / extent;
    g.position_uv[0] = p.x;
    g.position_uv[1] = p.y;
    g.position_uv[2] = uv.x;
    g.position_uv[3] = uv.y;
    g.colour[0] = polygon.colour.r;
    g.colour[1] = polygon.colour.g;
    g.colour[2] = polygon.colour.b;
    g.colour[3] = polygon.colour.a;
    g.local_time[0] = local.x;
    g.local_time[1] = local.y;
    g.local_time[2] = time;
    g.local_time[3] = polygon.overlay_strength;
    g.kind[0] = static_cast<std::int32_t>(polygon.material);
    g.kind[1] = static_cast<std::int32_t>(polygon.overlay);
    g.blur = polygon.blur;
  };
  for (std::uint32_t i = 1; i + 1 < polygon.vertex_count; ++i) {
    emit(v[0]);
    emit(v[i]);
    emit(v[i + 1]);
  }
}

void Renderer::bind_sprite_attributes() {
  const auto stride = static_cast<GLsizei>(sizeof(SpriteVertex));
  auto at = [](std::size_t offset) { return reinterpret_cast<void*>(offset); };
  glBindBuffer(GL_ARRAY_BUFFER, sprite_buffer_);
  for (GLuint location = 0; location < 6; ++location) glEnableVertexAttribArray(location);
  glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteVertex, centre_size)));
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteVertex, angles)));
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteVertex, colour)));
  glVertexAttribPointer(3, 4, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteVertex, texture)));
  glVertexAttribIPointer(4, 4, GL_INT, stride, at(offsetof(SpriteVertex, kind)));
  glVertexAttribPointer(5, 1, GL_FLOAT, GL_FALSE, stride, at(offsetof(SpriteVertex, overlay_strength)));
}

// The index buffer is the same for every batch (sprite i: its corners
// 0 1 2 and 2 1 3), so it is only rewritten when a batch outgrows it. It is
// made at the first batch for kFirstSprites sprites (several times
// what a style draws at its defaults: the impressionist draws about 3,400
// strokes), so a show whose sprite count climbs after its first frames does
// not allocate in its steady frame loop.
void Renderer::ensure_sprite_indices(std::size_t sprites) {
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, sprite_index_buffer_);  // recorded in the bound VAO
  if (sprites <= sprite_index_capacity_) return;
  sprite_index_capacity_ = std::max({sprites, sprite_index_capacity_ * 2, kFirstSprites});
  sprite_indices_.resize(sprite_index_capacity_ * 6);
  for (std::size_t i = 0; i < sprite_index_capacity_; ++i) {
    const auto v = static_cast<std::uint32_t>(i * 4);
    const std::uint32_t quad[6] = {v, v + 1, v + 2, v + 2, v + 1, v + 3};
    std::copy(quad, quad + 6, sprite_indices_.begin() + static_cast<std::ptrdiff_t>(i * 6));
  }
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(sprite_indices_.size() * sizeof(std::uint32_t)),
               sprite_indices_.data(), GL_STATIC_DRAW);
}

void Renderer::draw_sprites(std::size_t first, std::size_t count, SpriteProgram which) {
  if (count == 0) return;
  if (which == distance_sprites) {
    // Opaque, the nearest wins: no blending (a read saved per pixel).
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_BLEND);
  } else {
    glDisable(GL_DEPTH_TEST);
  }
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(count * 6), GL_UNSIGNED_INT,
                 reinterpret_cast<void*>(first * 6 * sizeof(std::uint32_t)));
  glEnable(GL_BLEND);
}

Renderer::BuiltPass& Renderer::pass_program(const live::PassProgram& declared) {
  for (BuiltPass& known : pass_programs_)
    if (known.declared == &declared) return known;
  // First met (a style outside the catalogue): built now, once.
  BuiltPass& added = pass_programs_.emplace_back();
  added.declared = &declared;
  added.program = &shaders_.load("full_frame.vert", std::string(declared.fragment_file));
  return added;
}

bool Renderer::draw_passes(const live::SliceBatch& batch, live::PassStage stage, const FrameRing& ring,
                           RenderTarget& target) {
  bool drew = false;
  for (const live::FullFramePass& pass : batch.passes) {
    if (!pass.program || pass.program->stage != stage) continue;
    BuiltPass& p = pass_program(*pass.program);
    refresh_uniforms(*p.program, p.uniforms);
    const bool over_distance = stage == live::PassStage::distance_field;
    glDisable(GL_DEPTH_TEST);
    if (over_distance) {
      // Blended over the picture, reading the depth it is drawn beside.
      target.bind_colour_only();
      glActiveTexture(GL_TEXTURE2);
      glBindTexture(GL_TEXTURE_2D, target.depth_texture());
      glActiveTexture(GL_TEXTURE0);
    } else {
      glDisable(GL_BLEND);  // every pixel written: nothing under it to read
    }
    glUseProgram(p.program->id());
    set_common_uniforms(p.uniforms, ring, target);
    glUniform1i(p.uniforms.depth, 2);
    glUniform1f(p.uniforms.time, since_oldest(pass.time, ring));
    glUniform4fv(p.uniforms.pass, live::FullFramePass::kValues, &pass.values[0].x);
    glBindVertexArray(empty_vao_);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    if (over_distance) {
      glActiveTexture(GL_TEXTURE2);
      glBindTexture(GL_TEXTURE_2D, 0);
      glActiveTexture(GL_TEXTURE0);
      target.bind();
    } else {
      glEnable(GL_BLEND);
    }
    drew = true;
  }
  return drew;
}

void Renderer::draw(const live::SliceBatch& batch, const FrameRing& ring, const PatternLibrary& patterns,
                    RenderTarget& target, const FrameRing* second, double second_shift) {
  const bool has_second = second && second->texture() != 0 && second->newest() >= second->oldest();
  target.bind();
  target.invalidate();
  // --alpha: transparent where nothing is drawn; a video background or a
  // background pass writes every pixel over it anyway.
  if (alpha_ && !batch.background_video) glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
  else glClearColor(batch.background.r, batch.background.g, batch.background.b, batch.background.a);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_BLEND);
  // The colour as ever; alpha as coverage (an opaque picture stays opaque).
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D_ARRAY, ring.texture());
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D_ARRAY, patterns.texture());
  if (ring.texture() == 0) return;  // nothing has arrived yet: the background alone

  const bool background_covered = draw_passes(batch, live::PassStage::background, ring, target);

  // Sprites: the video background (if any) first, then the batch's own.
  // Room for as many as the index buffer's first size at the first batch,
  // for the same reason (ensure_sprite_indices).
  sprite_vertices_.clear();
  if (sprite_vertices_.capacity() < 4 * kFirstSprites) sprite_vertices_.reserve(4 * kFirstSprites);
  if (!background_covered && batch.background_video && !blit_background(batch, ring, target)) {
    live::Sprite background;
    background.material = live::Material::video;
    background.source_time = batch.background_time;
    add_sprite(background, ring);
  }
  const std::size_t first_batch_sprite = sprite_vertices_.size() / 4;
  const std::size_t sprite_count = first_batch_sprite + batch.sprites.size();
  for (const live::Sprite& sprite : batch.sprites) add_sprite(sprite, ring);
  polygon_vertices_.clear();
  polygon_runs_.clear();
  for (const live::Polygon& polygon : batch.polygons) {
    const std::size_t before = polygon_vertices_.size();
    const bool from_second = has_second && polygon.video_source == 1 && polygon.material == live::Material::video;
    const FrameRing& source = from_second ? *second : ring;
    add_polygon(batch, polygon, source, from_second ? second_shift : 0.0, target);
    const std::size_t added = polygon_vertices_.size() - before;
    if (added == 0) continue;
    const PolygonProgram which = program_for(polygon);
    if (!polygon_runs_.empty() && polygon_runs_.back().program == which && polygon_runs_.back().ring == &source)
      polygon_runs_.back().count += added;
    else
      polygon_runs_.push_back({before, added, which, &source});
  }

  stream(sprite_buffer_, sprite_vertices_.data(), sprite_vertices_.size() * sizeof(SpriteVertex), sprite_capacity_);
  stream(polygon_buffer_, polygon_vertices_.data(), polygon_vertices_.size() * sizeof(PolygonVertex),
         polygon_capacity_);

  glBindVertexArray(sprite_vao_);
  bind_sprite_attributes();
  ensure_sprite_indices(sprite_count);
  if (first_batch_sprite > 0) {
    // The video background is opaque and covers the frame: no blending (on
    // a software rasteriser that is a read of every pixel saved).
    glDisable(GL_BLEND);
    use_sprite_program(video_sprites, ring, target);
    draw_sprites(0, first_batch_sprite, video_sprites);
    glEnable(GL_BLEND);
  }

  if (!polygon_runs_.empty()) {
    glDisable(GL_DEPTH_TEST);
    glBindVertexArray(polygon_vao_);
    for (const PolygonRun& run : polygon_runs_) {
      refresh_uniforms(*polygon_programs_[run.program], polygon_uniforms_[run.program]);
      glUseProgram(polygon_programs_[run.program]->id());
      set_common_uniforms(polygon_uniforms_[run.program], *run.ring, target);
      glActiveTexture(GL_TEXTURE0);
      glBindTexture(GL_TEXTURE_2D_ARRAY, run.ring->texture());
      glDrawArrays(GL_TRIANGLES, static_cast<GLint>(run.first), static_cast<GLsizei>(run.count));
    }
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D_ARRAY, ring.texture());
    glBindVertexArray(sprite_vao_);
  }

  // Runs of sprites that share a program, in batch order.
  bool drew_distance_field = false;
  std::size_t run_start = first_batch_sprite;
  while (run_start < sprite_count) {
    const SpriteProgram which = program_for(batch.sprites[run_start - first_batch_sprite]);
    std::size_t run_end = run_start + 1;
    while (run_end < sprite_count && program_for(batch.sprites[run_end - first_batch_sprite]) == which)
      ++run_end;
    use_sprite_program(which, ring, target);
    draw_sprites(run_start, run_end - run_start, which);
    drew_distance_field |= which == distance_sprites;
    run_start = run_end;
  }
  glDisable(GL_DEPTH_TEST);
  if (drew_distance_field) draw_passes(batch, live::PassStage::distance_field, ring, target);
  glBindVertexArray(0);
}

void Renderer::warm_up(const FrameRing& ring, const PatternLibrary& patterns, RenderTarget& target) {
  live::SliceBatch batch;
  // The passes of stage background, each writing every pixel unblended.
  for (const BuiltPass& built : pass_programs_)
    if (built.declared->stage == live::PassStage::background) batch.passes.push_back({built.declared, 0.0, {}});
  draw(batch, ring, patterns, target);

  // Every sprite and polygon program (tiny ones), over the video background
  // drawn as a sprite (a time between two frames), then the passes of stage
  // distance_field over the distance-field sprites.
  batch.clear();
  batch.background_video = true;
  batch.background_time = static_cast<double>(std::max<std::int64_t>(ring.oldest(), 0)) + 0.5;
  auto sprite = [&](live::Material material, live::Pattern atlas, live::Pattern overlay) {
    live::Sprite& s = batch.sprites.emplace_back();
    s.size = {0.01f, 0.01f};
    s.material = material;
    s.atlas = atlas;
    s.overlay = overlay;
    s.source_time = batch.background_time;
  };
  sprite(live::Material::flat, live::Pattern::none, live::Pattern::none);
  sprite(live::Material::atlas, live::Pattern::soft_brush, live::Pattern::paper);
  sprite(live::Material::video, live::Pattern::none, live::Pattern::none);
  sprite(live::Material::distance_field, live::Pattern::none, live::Pattern::none);
  sprite(live::Material::flat, live::Pattern::none, live::Pattern::none);  // blended again after the depth-tested run
  auto polygon = [&](live::Material material, live::Pattern overlay, float blur) {
    live::Polygon& p = batch.polygons.emplace_back();
    p.first_vertex = static_cast<std::uint32_t>(batch.polygon_vertices.size());
    p.vertex_count = 3;
    p.material = material;
    p.overlay = overlay;
    p.blur = blur;
    p.source_time = batch.background_time;
    for (const glm::vec2 v : {glm::vec2(0.0f, 0.0f), glm::vec2(0.01f, 0.0f), glm::vec2(0.0f, 0.01f)})
      batch.polygon_vertices.push_back(v);
  };
  polygon(live::Material::flat, live::Pattern::none, 0.0f);
  polygon(live::Material::video, live::Pattern::none, 0.0f);
  polygon(live::Material::video, live::Pattern::paper, 0.0f);
  polygon(live::Material::video, live::Pattern::paper, 1.0f);
  for (const BuiltPass& built : pass_programs_)
    if (built.declared->stage == live::PassStage::distance_field) batch.passes.push_back({built.declared, 0.0, {}});
  draw(batch, ring, patterns, target);

  // The video background at a whole frame: blitted (where the ring holds one).
  batch.clear();
  batch.background_video = true;
  batch.background_time = static_cast<double>(std::max<std::int64_t>(ring.oldest(), 0));
  draw(batch, ring, patterns, target);
  glFinish();
}

}  // namespace cubism::render
