#pragma once
// Decimation for display: a long series (a 10-minute scan at 1 kHz has 600k samples) is cut into
// buckets and each bucket keeps its smallest and its largest value, in time order, so that every
// peak stays visible at a few thousand points. NaN samples are gaps; a bucket without any
// finite sample becomes one NaN (a break in the line).
#include <cstddef>
#include <vector>

namespace robus::report {

struct DecimatedSeries {
  std::vector<double> t;
  std::vector<double> v;
};

// At most max(max_points, 2) points; the series itself when it has no more than max_points.
// `t` and `v` have the same length.
DecimatedSeries decimate_min_max(const std::vector<double>& t, const std::vector<double>& v, std::size_t max_points);

}  // namespace robus::report
