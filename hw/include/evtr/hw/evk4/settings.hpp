#pragma once
/// The EVK4's settings (docs/hardware.md, "The EVK4"): biases, region of interest and event rate
/// control, as config section `camera` gives them, checked against the IMX636's ranges before
/// anything reaches the device. Pure: no device, no OpenEB.

#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/events/event.hpp"

namespace evtr::evk4 {

/// The IMX636's five adjustable biases, as offsets from the factory default (0 = default). The
/// defaults are the paper's (its Section IV). bias_diff is never changed.
struct Biases {
  int diff_on = 40;   ///< bias_diff_on: ON contrast threshold
  int diff_off = 40;  ///< bias_diff_off: OFF contrast threshold
  int fo = -35;       ///< bias_fo: low-pass filter (pixel bandwidth)
  int hpf = 0;        ///< bias_hpf: high-pass filter
  int refr = 0;       ///< bias_refr: refractory period

  friend bool operator==(const Biases&, const Biases&) = default;
};

/// One bias's name on the device and its IMX636 ranges (allowed, and recommended by Prophesee).
struct BiasRange {
  std::string_view name;  ///< "bias_diff_on", ...
  int min, max;           ///< the device refuses values outside
  int recommended_min, recommended_max;
};

/// The IMX636's ranges, in the order of Biases' fields.
std::span<const BiasRange> imx636_bias_ranges() noexcept;

/// The camera's settings: config section `camera` (docs/parameters.md).
struct CameraSettings {
  Biases biases;               ///< the biases (the paper's by default)
  std::string bias_file;       ///< a Metavision .bias file whose values replace `biases` (empty: none)
  int roi_x = 0, roi_y = 0;    ///< the region of interest's corner, sensor pixels
  int roi_width = 0;           ///< its size; 0 (with roi_height 0): the whole sensor
  int roi_height = 0;
  double erc_mev_s = 0.0;      ///< event rate control: the camera drops events above this rate (0: off)

  bool roi() const noexcept { return roi_width > 0 && roi_height > 0; }
};

/// Errors name the key and the range: "camera.bias_fo: 300 is outside the IMX636's -150..200".
/// Values outside the recommended range but allowed pass (the caller may warn: see warnings()).
Result<void> check(const CameraSettings& settings, Geometry sensor = kImx636Geometry);

/// Allowed values outside Prophesee's recommended range, one line each.
std::vector<std::string> warnings(const Biases& biases);

/// Reads a Metavision .bias file ("% comment" header lines, then "VALUE % NAME" per line, VALUE
/// decimal or 0x hex) over `base`: the biases it names replace base's. Errors name the file and
/// the line: an unreadable line, an unknown bias, bias_diff (never changed), a value out of range.
Result<Biases> read_bias_file(const std::filesystem::path& path, const Biases& base = {});

/// The biases in force: `settings.biases`, or its bias file's over them.
Result<Biases> effective_biases(const CameraSettings& settings);

/// The camera settings in force as the key/value list saved with every map (map.yaml `camera`):
/// the camera's serial and firmware beside biases, ROI and ERC.
std::map<std::string, std::string> describe(const Biases& biases, const CameraSettings& settings, const std::string& serial,
                                            const std::string& firmware);

/// The keys whose values differ between the map's settings and today's, one line each
/// ("bias_fo: -35 in the map, -20 now"); a key only one side has counts as differing. The
/// camera's serial and firmware differ without harm (another unit) and are named too.
std::vector<std::string> differences(const std::map<std::string, std::string>& map, const std::map<std::string, std::string>& now);

}  // namespace evtr::evk4
