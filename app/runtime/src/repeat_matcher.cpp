#include "evtr/app/repeat_matcher.hpp"

#include <algorithm>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "evtr/frames/png.hpp"

namespace evtr::app {

namespace fs = std::filesystem;

const char* method_name(RepeatMethod m) noexcept {
  switch (m) {
    case RepeatMethod::event: return "event";
    case RepeatMethod::event_time: return "event-time";
    case RepeatMethod::odom: return "odom";
    case RepeatMethod::dallosto: return "dallosto";
    case RepeatMethod::nourizadeh: return "nourizadeh";
  }
  return "?";
}

Result<RepeatMethod> parse_method(const std::string& name) {
  for (RepeatMethod m : all_methods())
    if (name == method_name(m)) return m;
  return fail(ErrorCode::invalid_argument,
              "unknown method '" + name + "' (expected event, event-time, odom, dallosto or nourizadeh)");
}

std::vector<RepeatMethod> all_methods() {
  return {RepeatMethod::event, RepeatMethod::event_time, RepeatMethod::odom, RepeatMethod::dallosto,
          RepeatMethod::nourizadeh};
}

bool uses_events(RepeatMethod m) noexcept { return m == RepeatMethod::event || m == RepeatMethod::event_time; }
bool uses_gray(RepeatMethod m) noexcept { return m == RepeatMethod::dallosto || m == RepeatMethod::nourizadeh; }

Result<MethodFrames> load_method_frames(const TopometricMap& map, const fs::path& dir, RepeatMethod method) {
  MethodFrames out;
  const std::size_t n = map.nodes.size();
  if (method == RepeatMethod::event) {
    out.events = map.frames;
  } else if (method == RepeatMethod::event_time) {
    out.events.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const fs::path file = dir / "time" / fmt::format("{:06d}.png", i);
      auto f = read_frame_png(file);
      if (!f) return fail(f.error().code, file.string() + ": " + f.error().message + " (a map from `evtr sim teach` has time/)");
      out.events.push_back(std::move(*f));
    }
  } else if (uses_gray(method)) {
    out.gray.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const fs::path file = dir / "gray" / fmt::format("{:06d}.png", i);
      cv::Mat img = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
      if (img.empty())
        return fail(ErrorCode::not_found,
                    file.string() + ": cannot read the conventional teach frame (a map from `evtr sim teach` has gray/)");
      out.gray.push_back(GrayFrame{0, img.cols, img.rows, std::vector<std::uint8_t>(img.data, img.data + img.total())});
    }
  }
  return out;
}

Result<RepeatMatcher> RepeatMatcher::make(const MapParameters& p, const MethodFrames& frames, const Config& config,
                                          RepeatMethod method, bool measure_plans) {
  RepeatMatcher mm;
  mm.method_ = method;
  if (uses_events(method)) {
    MatchConfig mc = config.match_config();
    mc.values = p.values;
    mc.compress = p.compress;
    mc.fov_rad = p.fov_rad;
    mc.max_candidates = 64;
    mc.measure_plans = measure_plans;
    auto matcher = Matcher::make(mc, p.frame.width, p.frame.height);
    if (!matcher) return std::unexpected(matcher.error());
    mm.event_.emplace(std::move(*matcher));
    mm.event_teach_.reserve(frames.events.size());
    for (const BinaryFrame& frame : frames.events) {
      auto prepared = mm.event_->prepare(frame.view());
      if (!prepared) return std::unexpected(prepared.error());
      mm.event_teach_.push_back(std::move(*prepared));
    }
  } else if (uses_gray(method)) {
    auto pre = NccPreprocessor::make();
    if (!pre) return std::unexpected(pre.error());
    mm.pre_.emplace(std::move(*pre));
    auto ncc = NccMatcher::make();
    if (!ncc) return std::unexpected(ncc.error());
    mm.ncc_.emplace(std::move(*ncc));
    mm.ncc_teach_.reserve(frames.gray.size());
    FloatImage norm;
    for (const GrayFrame& g : frames.gray) {
      if (auto ok = mm.pre_->process(g, norm); !ok) return std::unexpected(ok.error());
      auto prepared = mm.ncc_->prepare(norm);
      if (!prepared) return std::unexpected(prepared.error());
      mm.ncc_teach_.push_back(std::move(*prepared));
    }
  }
  return mm;
}

Result<void> RepeatMatcher::match(const RepeatFrame& frame, std::span<const std::uint32_t> nodes,
                                  std::vector<CandidateMatch>& out, CorrelationCurves* curves) {
  if (curves != nullptr) curves->resize(0, 0);
  if (event_) {
    if (frame.events.data == nullptr) return fail(ErrorCode::invalid_argument, "match: an event method needs an event frame");
    CorrelationCurves* want = nodes.size() <= 64 ? curves : nullptr;
    return in_chunks(nodes, event_teach_, event_ptrs_, out,
                     [&](auto ptrs, auto& part) { return event_->match(frame.events, ptrs, part, want); });
  }
  if (ncc_) {
    if (frame.gray == nullptr) return fail(ErrorCode::invalid_argument, "match: an NCC baseline needs a conventional frame");
    if (auto ok = pre_->process(*frame.gray, query_); !ok) return std::unexpected(ok.error());
    return in_chunks(nodes, ncc_teach_, ncc_ptrs_, out, [&](auto ptrs, auto& part) { return ncc_->match(query_, ptrs, part); });
  }
  return fail(ErrorCode::state, fmt::format("match: method {} matches no frames", method_name(method_)));
}

// Matches in batches of the matchers' 64-candidate limit (global localisation matches every node).
template <class Teach, class Fn>
Result<void> RepeatMatcher::in_chunks(std::span<const std::uint32_t> nodes, const std::vector<Teach>& teach,
                                      std::vector<const Teach*>& ptrs, std::vector<CandidateMatch>& out, Fn&& match) {
  out.clear();
  for (std::size_t at = 0; at < nodes.size(); at += 64) {
    const std::size_t k = std::min<std::size_t>(64, nodes.size() - at);
    ptrs.clear();
    for (std::size_t i = 0; i < k; ++i) {
      if (nodes[at + i] >= teach.size())
        return fail(ErrorCode::invalid_argument, fmt::format("match: node {} is not in the map ({} nodes)", nodes[at + i], teach.size()));
      ptrs.push_back(&teach[nodes[at + i]]);
    }
    if (auto ok = match(std::span<const Teach* const>(ptrs), part_); !ok) return ok;
    out.insert(out.end(), part_.begin(), part_.end());
  }
  return {};
}

}  // namespace evtr::app
