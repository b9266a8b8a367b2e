// The input bank of a live show (`live --input A --input B ...`, `--deck`):
// one scene an input (docs/architecture.md, "The input bank"), the
// performer's triggers switching which of them the picture shows.
//
// Every input is a Scene as an installation's turn is one (its engine, cube
// and picture of its own; cameras and synthetic inputs shared through a
// SourceHub), opened at the start and kept filling: its clock runs, its
// frames are uploaded and its controls applied every frame, so a switch to
// it is instant. Only the scenes the picture shows (one; two while an input
// crossfade runs) are sliced and drawn.
//
// Input 0's scene holds the performer's controls (the devices, the control
// log, the panel): each parameter change it makes is passed on, by name, to
// every other scene that has the parameter, so the knobs act on whatever
// is shown while a deck scene's own preset and `set` hold until a knob moves.
//
// A trigger ("N" or a name) takes effect at the next beat or bar of the
// tempo where mix.quantize asks, and then once the input has a time to show
// (its look-ahead filled); until then the current picture stays (counted:
// held_frames). It cuts, or crossfades over mix.input_fade seconds. Both are
// the input switched to's own: input 0's (--set, --quantize, a knob: passed
// on to every scene), or a deck scene's own `set` of them, the switch into
// that scene (input 0's mix.quantize holds style switches and preset
// recalls too). Each switch goes into the control log at the frame it takes effect.
//
// A style switch (a key, the panel, /cubism/style) is asked of every
// scene's engine; each shows it once its own style has caught up, shown or
// not, and logs it then, naming the input ("input": N), so a replay
// switches each input at its own frame.
//
// Layer b's own input (/cubism/b/input N): input N's whole picture laid
// over the shown one by mix.crossfade (the shown scene's own layer b, if it
// has one, stays within its picture); triggered, quantised and logged as
// layer a's are, a cut. Triggering the shown input there ends it.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "app/deck.hpp"
#include "app/live_desk.hpp"
#include "app/scene.hpp"

namespace cubism::app {

// The bank's own mix parameters: the input crossfade's length and the
// quantisation of triggers (of style switches and preset recalls too, in
// any live run). Input 0's are the bank's.
struct BankParamIds {
  live::ParamId input_fade = -1;  // mix.input_fade: seconds, 0: a cut
  live::ParamId quantize = -1;    // mix.quantize: off, beat, bar
};
BankParamIds declare_bank_params(live::ParamSet& params);
// Those declared on `params` (every scene's: make_scene declares them).
BankParamIds find_bank_params(const live::ParamSet& params);
// The bank's sets (split_bank_sets) and --quantize on `params`: "" or what is wrong.
std::string apply_bank_sets(const std::vector<std::string>& bank_sets, const std::string& quantize,
                            live::ParamSet& params);

// The inputs `options` declares, as a deck's scenes: its deck file's, or
// `input` and `more_inputs` with the run's styles, preset and sets (files
// loop, the transport's default). "" or the one line that says what is wrong.
std::string bank_inputs(const SessionOptions& options, Deck& out);

// `options.sets` less the bank's own parameters (mix.input_fade,
// mix.quantize), which the scenes do not have; those go to `bank_sets`.
void split_bank_sets(SessionOptions& options, std::vector<std::string>& bank_sets);
// The same for a list of NAME=VALUE (a deck scene's `set`): appended to `bank_sets`.
void split_bank_sets(std::vector<std::string>& sets, std::vector<std::string>& bank_sets);

// `source` (open) as frames of width x height, its picture fitted inside
// them, centred, with black bars where its aspect differs (a letterbox or a
// pillarbox); the source itself where it is that size already. Pooled: no
// allocation once its frames recycle. Runs on the caller of next().
std::unique_ptr<capture::FrameSource> letterboxed(std::unique_ptr<capture::FrameSource> source, int width, int height);

// Whether a bank plays `scene`'s input through a clip transport: a file
// (not a camera, not a synthetic input) whose deck says `transport = true`,
// or says nothing and `--transport` was given.
bool plays_through_transport(const DeckScene& scene, bool transport_option);

// Before the first frame (live): input `input`'s transport, driven by
// `performer` (input 0's controls), starts as its deck scene's [transport]
// says: playing, speed, loop points (clip frames), cue points; given a
// speed or loop points, from the loop's in point (its out point in reverse).
void start_transport(Controls& performer, std::size_t input, const DeckTransport& deck);

class InputBank {
 public:
  struct Input {
    std::string name;
    std::unique_ptr<Scene> scene;
    std::unique_ptr<LiveTime> time;
    std::optional<double> t;      // this frame's time, if it has one
    std::int64_t newest = -1;     // the newest analysed frame t was chosen by
    std::vector<live::ParamId> from_master;  // input 0's parameter id -> this scene's (-1: it has none)
    std::int64_t frames_seen = -1;           // the engine's frames in, when last looked at
    std::chrono::steady_clock::time_point last_input = std::chrono::steady_clock::now();
  };

  // `inputs[0]` holds the performer's controls. Every scene has its GL side
  // attached. Every input's clip transport (a file's, where the bank plays
  // them through one) goes to input 0's controls, started as `deck` says.
  InputBank(std::vector<Input> inputs, const Deck& deck, const BankParamIds& ids);

  // Starts every scene's engine.
  void start();
  // A frame, `elapsed` seconds after the last: every input's clock and its
  // uploads. False while input 0 has no time to show (its look-ahead fills).
  bool advance(double elapsed);
  // Input 0's controls at `now_ns` (the performer's), the bank's triggers
  // taken from them, the parameter changes passed on, every scene's frame
  // begun. The actions for the driver (the freeze).
  FrameActions take_controls(std::int64_t now_ns, double beats);
  // The inputs shown sliced and drawn into picture(), crossfaded while a fade
  // runs. False if the shown input had no time to show (the outputs hold).
  bool draw(std::int64_t now_ns, double beats);

  // What draw() made (before the first: the shown input's picture).
  render::RenderTarget& picture() { return picture_ ? *picture_ : inputs_[shown_].scene->picture(); }
  Scene& master() { return *inputs_[0].scene; }
  LiveTime& master_time() { return *inputs_[0].time; }
  double log_t() const { return log_t_; }  // what the control log is stamped with: input 0's time (it never goes back)
  std::size_t size() const { return inputs_.size(); }
  Input& input(std::size_t i) { return inputs_[i]; }

  std::size_t shown() const { return shown_; }   // layer a's input (while a crossfade runs: the one it goes to)
  std::optional<std::size_t> shown_b() const { return b_input_; }  // layer b's own input, if it has one
  float fade() const { return incoming_ ? fade_ : 0.0f; }
  std::optional<std::size_t> cued() const { return cued_; }
  // With a performer's screen: draw() draws the cued input too (where it is
  // not drawn already), for its preview, and every input draws its layer a
  // apart while its b shows (the layer previews are the shown input's).
  // After the GPU sides are attached.
  void preview_cued(bool wanted);
  bool previewing() const { return preview_cued_; }
  // The cued input's picture as the last draw() left it; null while nothing
  // is cued, its look-ahead fills or no preview is wanted.
  const render::RenderTarget* cued_picture() const { return cued_picture_; }
  // Layer b's own input's picture as the last draw() laid it over the shown
  // (its layer b preview); null where it laid none.
  const render::RenderTarget* b_picture() const { return b_picture_; }
  std::int64_t switches() const { return switches_; }
  std::int64_t held_frames() const { return held_frames_; }

  // Render replaying a control log (`render --controls` with a bank): the
  // frame's times, one an input (none: it has no frame to show), chosen by
  // the render clock instead of advance()'s live clocks, and the uploads.
  // False while input 0 has no time. `times` has size() entries.
  bool advance_rendered(const std::vector<std::optional<double>>& times);
  // Render: take_controls(), the logged switches going ahead at this frame
  // (the live run logged them at the frame they took effect, quantised
  // already): none waits for a beat again.
  FrameActions take_logged_controls(std::int64_t now_ns, double beats);

 private:
  struct Trigger {
    std::size_t input = 0;
    std::int64_t cause = -1;
    double at_beat = 0.0;  // quantised: takes effect from this beat on
  };
  enum class Kind { input, input_b, cue };
  void trigger(std::string_view target, std::int64_t cause, double beats, Kind kind);
  bool waits(const Trigger& trigger, double beats) const;
  void take_pending_b(double beats);
  void pass_on_changes();
  void take_pending(std::int64_t now_ns, double beats);
  void frame_of(Input& input, std::int64_t now_ns, double beats);

  std::vector<Input> inputs_;
  std::vector<DeckScene> deck_scenes_;  // for the names triggers use
  BankParamIds ids_;
  std::vector<BankParamIds> own_ids_;  // each input's own mix.input_fade and mix.quantize
  live::ParamSnapshot passed_on_;  // input 0's values as last passed on
  std::size_t shown_ = 0;
  std::optional<std::size_t> outgoing_;  // while a crossfade runs: the input it leaves
  bool incoming_ = false;                // a crossfade runs
  std::int64_t fade_start_ns_ = 0;
  double fade_seconds_ = 0.0;
  float fade_ = 0.0f;
  std::optional<Trigger> pending_, pending_b_;
  std::optional<std::size_t> b_input_;
  live::ParamId crossfade_id_ = -1;  // input 0's mix.crossfade: layer b's own input over the shown
  std::optional<std::size_t> cued_;
  double log_t_ = 0.0;
  double elapsed_ = 0.0;  // seconds since the frame before
  std::int64_t switches_ = 0, held_frames_ = 0;
  FrameActions master_actions_;
  render::RenderTarget* picture_ = nullptr;
  bool preview_cued_ = false;
  const render::RenderTarget* cued_picture_ = nullptr;
  const render::RenderTarget* b_picture_ = nullptr;
};

// The bank's scenes of `deck`, in its order, into `out`: each of its deck
// scene on `base` (make_configured_scene; `paced`: live), its file looping
// as its scene's transport says and played through a clip transport where
// the deck or `transport_option` (--transport) asks, or where input 0's
// replayed log has transport lines for it (render); input 0 with `input0_controls` (live: the
// performer's devices; render: the replayed log) and deciding the output's
// size (`base` takes its width and height), the others letterboxed to it.
// A failure names the input. Any thread (no GL).
Failure make_bank_inputs(const Deck& deck, SessionOptions& base, bool paced, bool transport_option,
                         SharedInputs& shared, const ConfigureControls& input0_controls,
                         std::vector<InputBank::Input>& out);

}  // namespace cubism::app
