#pragma once
/// Cross-track error (XTE) after Baril et al. (the paper's "Metrics"): for every ground-truth
/// repeat sample, the distance to the nearest ground-truth teach sample (the nearest sample
/// approximates the orthogonal projection onto the teach path). Also progress along the teach
/// path, for the fraction of a route a failed repeat completed.

#include <cstddef>
#include <span>
#include <vector>

#include "evtr/common/result.hpp"
#include "evtr/common/time.hpp"
#include "evtr/metrics/nearest.hpp"

namespace evtr {

/// One ground-truth position of the robot base (world frame).
struct TrackSample {
  TimeUs t_us = 0;  ///< time of the sample
  double x_m = 0.0;  ///< world x
  double y_m = 0.0;  ///< world y
};

/// The cross-track error of one repeat sample.
struct XteSample {
  TimeUs t_us = 0;              ///< time of the repeat sample
  double travelled_m = 0.0;     ///< ground-truth distance driven since the repeat's first sample
  double xte_m = 0.0;           ///< distance to the nearest teach sample
  std::size_t teach_index = 0;  ///< which teach sample that is
};

/// Summary statistics of a run's XTE samples.
struct XteStats {
  std::size_t count = 0;  ///< samples
  double mean_m = 0.0;    ///< mean
  double std_m = 0.0;     ///< population standard deviation (divides by count, as numpy.std)
  double max_m = 0.0;     ///< maximum
};

/// XTE samples grouped by distance travelled, for plots of XTE along the route.
struct XteBin {
  double from_m = 0.0;    ///< bin start (distance travelled)
  double to_m = 0.0;      ///< bin end
  std::size_t count = 0;  ///< samples in the bin (0: the robot covered the bin between two samples)
  double mean_m = 0.0;    ///< mean XTE in the bin (0 when empty)
  double max_m = 0.0;     ///< max XTE in the bin (0 when empty)
};

/// The positions of samples, for building a NearestPointIndex.
std::vector<Eigen::Vector2d> positions(std::span<const TrackSample> samples);

/// XTE of every repeat sample against a prebuilt index of the teach positions. Reuses `out`'s
/// capacity: allocation-free once it has room for the samples.
void cross_track_errors(const NearestPointIndex& teach, std::span<const TrackSample> repeat,
                        std::vector<XteSample>& out);

/// XTE of every repeat sample against the teach samples. Errors for no teach samples or
/// non-finite positions.
Result<std::vector<XteSample>> cross_track_errors(std::span<const TrackSample> teach,
                                                  std::span<const TrackSample> repeat);

/// Mean, population std and max of the samples' XTE (all zero for no samples).
XteStats xte_stats(std::span<const XteSample> samples) noexcept;

/// Groups samples into consecutive bins of `bin_m` metres travelled, from 0 to the last sample's
/// distance. Errors for a non-positive bin or more than 10^7 bins.
Result<std::vector<XteBin>> xte_by_distance(std::span<const XteSample> samples, double bin_m);

/// Length of the polyline through the samples.
double path_length_m(std::span<const TrackSample> samples) noexcept;

/// The furthest point along the teach path the repeat reached, as the arc length (metres from
/// the teach start) of its projection onto the teach polyline. The projection is tracked from the
/// teach start and each repeat sample only looks within `window_m` of arc length of the previous
/// one, so routes that pass close to themselves (loops, out-and-back, circular routes whose end
/// is their start) do not count as finished early. Repeat samples must be dense compared with
/// `window_m` (ground truth at 10 Hz or more is). Errors for fewer than two teach samples, a
/// non-positive window or non-finite positions; 0 for no repeat samples.
Result<double> furthest_progress_m(std::span<const TrackSample> teach, std::span<const TrackSample> repeat,
                                   double window_m = 2.0);

}  // namespace evtr
