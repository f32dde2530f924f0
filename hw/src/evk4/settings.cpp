#include "evtr/hw/evk4/settings.hpp"

#include <array>
#include <cctype>
#include <charconv>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

namespace evtr::evk4 {

namespace {

// ../shared/reference/prophesee-formats.md, "Live camera through OpenEB".
constexpr std::array<BiasRange, 5> kRanges{{
    {"bias_diff_on", -150, 200, -85, 140},
    {"bias_diff_off", -150, 200, -35, 190},
    {"bias_fo", -150, 200, -35, 55},
    {"bias_hpf", 0, 255, 0, 120},
    {"bias_refr", -50, 255, -20, 235},
}};

std::array<int*, 5> fields(Biases& b) { return {&b.diff_on, &b.diff_off, &b.fo, &b.hpf, &b.refr}; }
std::array<int, 5> values(const Biases& b) { return {b.diff_on, b.diff_off, b.fo, b.hpf, b.refr}; }

std::string trimmed(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return std::string(s);
}

}  // namespace

std::span<const BiasRange> imx636_bias_ranges() noexcept { return kRanges; }

Result<void> check(const CameraSettings& s, Geometry sensor) {
  const auto v = values(s.biases);
  for (std::size_t i = 0; i < kRanges.size(); ++i) {
    const BiasRange& r = kRanges[i];
    if (v[i] < r.min || v[i] > r.max)
      return fail(ErrorCode::invalid_argument, fmt::format("camera.{}: {} is outside the IMX636's {}..{}", r.name, v[i], r.min, r.max));
  }
  if (s.roi_width < 0 || s.roi_height < 0 || (s.roi_width == 0) != (s.roi_height == 0))
    return fail(ErrorCode::invalid_argument,
                fmt::format("camera.roi_width, roi_height: {} x {}: both 0 (the whole sensor) or both positive", s.roi_width, s.roi_height));
  if (s.roi() && (s.roi_x < 0 || s.roi_y < 0 || s.roi_x + s.roi_width > sensor.width || s.roi_y + s.roi_height > sensor.height))
    return fail(ErrorCode::invalid_argument, fmt::format("camera.roi: {}x{} at ({}, {}) does not fit the {}x{} sensor", s.roi_width,
                                                         s.roi_height, s.roi_x, s.roi_y, sensor.width, sensor.height));
  // The IMX636's ERC regulates between about 0 and 1 Gev/s (its readout limit); USB saturates near 50.
  if (!(s.erc_mev_s >= 0.0 && s.erc_mev_s <= 1000.0))
    return fail(ErrorCode::invalid_argument, fmt::format("camera.erc_mev_s: {} is not in [0, 1000] (0: off)", s.erc_mev_s));
  return {};
}

std::vector<std::string> warnings(const Biases& b) {
  std::vector<std::string> out;
  const auto v = values(b);
  for (std::size_t i = 0; i < kRanges.size(); ++i) {
    const BiasRange& r = kRanges[i];
    if (v[i] < r.recommended_min || v[i] > r.recommended_max)
      out.push_back(fmt::format("{} {} is outside Prophesee's recommended {}..{}", r.name, v[i], r.recommended_min, r.recommended_max));
  }
  return out;
}

Result<Biases> read_bias_file(const std::filesystem::path& path, const Biases& base) {
  if (path.extension() != ".bias")
    return fail(ErrorCode::invalid_argument, path.string() + ": a Metavision bias file ends in .bias");
  std::ifstream in(path);
  if (!in) return fail(ErrorCode::not_found, path.string() + ": cannot open the bias file");
  Biases b = base;
  auto field = fields(b);
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    const std::string text = trimmed(line);
    if (text.empty() || text.front() == '%') continue;  // the header, blank lines
    const auto where = [&](const std::string& why) {
      return fail(ErrorCode::invalid_argument, fmt::format("{}:{}: {}", path.string(), line_no, why));
    };
    std::istringstream ss(text);
    std::string value, sep, name;
    ss >> value >> sep >> name;
    if (value.empty() || sep != "%" || name.empty()) return where("'" + text + "' is not 'VALUE % bias_name'");
    int v = 0;
    const bool hex = value.size() > 2 && value[0] == '0' && (value[1] == 'x' || value[1] == 'X');
    const char* first = value.data() + (hex ? 2 : 0);
    const auto [end, ec] = std::from_chars(first, value.data() + value.size(), v, hex ? 16 : 10);
    if (ec != std::errc{} || end != value.data() + value.size()) return where("'" + value + "' is not a number");
    if (name == "bias_diff") return where("bias_diff is the reference the others are set against: evtr does not change it");
    std::size_t i = 0;
    while (i < kRanges.size() && kRanges[i].name != name) ++i;
    if (i == kRanges.size())
      return where(fmt::format("'{}' is not one of the IMX636's bias_diff_on, bias_diff_off, bias_fo, bias_hpf, bias_refr", name));
    if (v < kRanges[i].min || v > kRanges[i].max)
      return where(fmt::format("{} {} is outside the IMX636's {}..{}", name, v, kRanges[i].min, kRanges[i].max));
    *field[i] = v;
  }
  return b;
}

Result<Biases> effective_biases(const CameraSettings& s) {
  if (s.bias_file.empty()) return s.biases;
  return read_bias_file(s.bias_file, s.biases);
}

std::map<std::string, std::string> describe(const Biases& b, const CameraSettings& s, const std::string& serial, const std::string& firmware) {
  std::map<std::string, std::string> out;
  const auto v = values(b);
  for (std::size_t i = 0; i < kRanges.size(); ++i) out[std::string(kRanges[i].name)] = std::to_string(v[i]);
  out["roi"] = s.roi() ? fmt::format("{}x{}+{}+{}", s.roi_width, s.roi_height, s.roi_x, s.roi_y) : "off";
  out["erc_mev_s"] = s.erc_mev_s > 0.0 ? fmt::format("{:g}", s.erc_mev_s) : "off";
  out["serial"] = serial;
  out["firmware"] = firmware;
  return out;
}

std::vector<std::string> differences(const std::map<std::string, std::string>& map, const std::map<std::string, std::string>& now) {
  std::vector<std::string> out;
  auto it = map.begin();
  auto jt = now.begin();
  const auto side = [](const std::string& v) { return v.empty() ? std::string("nothing") : v; };
  while (it != map.end() || jt != now.end()) {
    if (jt == now.end() || (it != map.end() && it->first < jt->first)) {
      out.push_back(fmt::format("{}: {} in the map, not set now", it->first, side(it->second)));
      ++it;
    } else if (it == map.end() || jt->first < it->first) {
      out.push_back(fmt::format("{}: not in the map, {} now", jt->first, side(jt->second)));
      ++jt;
    } else {
      if (it->second != jt->second) out.push_back(fmt::format("{}: {} in the map, {} now", it->first, side(it->second), side(jt->second)));
      ++it;
      ++jt;
    }
  }
  return out;
}

}  // namespace evtr::evk4
