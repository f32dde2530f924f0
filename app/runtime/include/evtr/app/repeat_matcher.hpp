#pragma once
/// The matcher of a repeat method (docs/repeat.md, docs/baselines.md): event frames through the
/// FFT matcher, or conventional frames through Dall'Osto's preprocessing and NCC. Teach frames
/// are prepared once. No clock: the driver measures how long a match takes.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "evtr/app/config.hpp"
#include "evtr/baseline/ncc.hpp"
#include "evtr/baseline/preprocess.hpp"
#include "evtr/common/result.hpp"
#include "evtr/frames/frame.hpp"
#include "evtr/frames/gray_source.hpp"
#include "evtr/map/map_store.hpp"
#include "evtr/match/matcher.hpp"

namespace evtr::app {

/// The repeat methods of the evaluation (docs/repeat.md, docs/baselines.md).
enum class RepeatMethod : std::uint8_t {
  event,       ///< event VT&R: count windows, FFT matcher, SMC (the paper's system)
  event_time,  ///< the same with fixed-time windows (the ablation)
  odom,        ///< odometry only: the goal chain and the SMC without corrections
  dallosto,    ///< Dall'Osto et al.: patch-normalised grayscale, NCC, polar controller
  nourizadeh,  ///< Nourizadeh et al.: the same matcher with the SMC
};

/// "event", "event-time", "odom", "dallosto", "nourizadeh".
const char* method_name(RepeatMethod method) noexcept;
/// Parses a method name.
Result<RepeatMethod> parse_method(const std::string& name);
/// Every method, in table order.
std::vector<RepeatMethod> all_methods();
/// True for the methods that match event frames.
bool uses_events(RepeatMethod method) noexcept;
/// True for the methods that match conventional frames.
bool uses_gray(RepeatMethod method) noexcept;

/// A frame to match: an event frame or a conventional frame, and when it was taken.
struct RepeatFrame {
  FrameView events;                ///< the event frame (event methods)
  const GrayFrame* gray = nullptr; ///< the conventional frame (NCC baselines)
  TimeUs t_us = 0;                 ///< its time
};

/// The teach frames a method matches against, one per map node.
struct MethodFrames {
  std::vector<BinaryFrame> events;  ///< event frames: the map's own (count windows) or time/
  std::vector<GrayFrame> gray;      ///< conventional frames: gray/
};

/// Reads the frames `method` needs from a map directory: the map's frames for event, time/ for
/// event-time, gray/ for the NCC baselines, nothing for odom. Errors name the file.
Result<MethodFrames> load_method_frames(const TopometricMap& map, const std::filesystem::path& dir, RepeatMethod method);

/// Matches repeat frames against a method's teach frames. Single-threaded: one thread at a time
/// (the repeat loop's in the stepped and replay drivers, the matcher thread's live).
class RepeatMatcher {
 public:
  /// Prepares `frames` (from load_method_frames) for a map with these parameters; measure_plans
  /// as MatchConfig's (false: bit-identical results on every run).
  static Result<RepeatMatcher> make(const MapParameters& map, const MethodFrames& frames, const Config& config,
                                    RepeatMethod method, bool measure_plans = true);

  /// Matches one frame against `nodes` (any number: global localisation matches every node);
  /// `out` gets one match per node, in that order. With `curves`, an event method also returns
  /// every candidate's correlation curve (for windows of at most 64 nodes; left empty otherwise,
  /// and for the NCC baselines).
  Result<void> match(const RepeatFrame& frame, std::span<const std::uint32_t> nodes, std::vector<CandidateMatch>& out,
                     CorrelationCurves* curves = nullptr);

  /// The method.
  RepeatMethod method() const noexcept { return method_; }
  /// Teach frames prepared.
  std::size_t nodes() const noexcept { return event_teach_.size() + ncc_teach_.size(); }

 private:
  template <class Teach, class Fn>
  Result<void> in_chunks(std::span<const std::uint32_t> nodes, const std::vector<Teach>& teach,
                         std::vector<const Teach*>& ptrs, std::vector<CandidateMatch>& out, Fn&& match);

  RepeatMethod method_ = RepeatMethod::event;
  std::vector<CandidateMatch> part_;
  std::optional<Matcher> event_;
  std::vector<PreparedTeach> event_teach_;
  std::vector<const PreparedTeach*> event_ptrs_;
  std::optional<NccPreprocessor> pre_;
  std::optional<NccMatcher> ncc_;
  std::vector<NccTeach> ncc_teach_;
  std::vector<const NccTeach*> ncc_ptrs_;
  FloatImage query_;
};

}  // namespace evtr::app
