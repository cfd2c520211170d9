#include "report/decimation.h"

#include <algorithm>
#include <cmath>

namespace robus::report {

DecimatedSeries decimate_min_max(const std::vector<double>& t, const std::vector<double>& v,
                                 std::size_t max_points) {
  DecimatedSeries out;
  const std::size_t n = std::min(t.size(), v.size());
  if (n <= max_points) {
    out.t.assign(t.begin(), t.begin() + static_cast<std::ptrdiff_t>(n));
    out.v.assign(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n));
    return out;
  }
  const std::size_t buckets = std::max<std::size_t>(1, max_points / 2);
  out.t.reserve(2 * buckets);
  out.v.reserve(2 * buckets);
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t begin = b * n / buckets, end = (b + 1) * n / buckets;
    std::size_t lo = end, hi = end;
    for (std::size_t i = begin; i < end; ++i) {
      if (!std::isfinite(v[i])) continue;
      if (lo == end || v[i] < v[lo]) lo = i;
      if (hi == end || v[i] > v[hi]) hi = i;
    }
    if (lo == end) {  // all NaN: a gap (once)
      if (out.v.empty() || std::isfinite(out.v.back())) {
        out.t.push_back(t[begin]);
        out.v.push_back(NAN);
      }
      continue;
    }
    const std::size_t first = std::min(lo, hi), second = std::max(lo, hi);
    out.t.push_back(t[first]);
    out.v.push_back(v[first]);
    if (second != first) {
      out.t.push_back(t[second]);
      out.v.push_back(v[second]);
    }
  }
  return out;
}

}  // namespace robus::report
