#include "ribs/rib_delineation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.h"

namespace robus::ribs {

const char* to_string(Strategy s) { return s == Strategy::kPaper ? "paper" : "bisect"; }

const char* to_string(PointClass c) {
  switch (c) {
    case PointClass::kRib: return "rib";
    case PointClass::kSoft: return "soft";
    case PointClass::kFailed: return "failed";
  }
  return "?";
}

const char* to_string(RowSide::Status s) {
  switch (s) {
    case RowSide::Status::kNotSearched: return "not_searched";
    case RowSide::Status::kBoundary: return "boundary";
    case RowSide::Status::kBorder: return "border";
    case RowSide::Status::kFailed: return "failed";
  }
  return "?";
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string mm(double m) {
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << 1e3 * m << " mm";
  return s.str();
}

class Delineator {
 public:
  Delineator(const std::vector<LateralPath>& rows, const NormalAt& normal_at, const StiffnessProber& probe,
             const RibDelineationOptions& o)
      : rows_(rows), normal_at_(normal_at), probe_(probe), o_(o) {}

  // Arc length from the centre to the lateral border on one side of a path.
  double reach(int row, Side side) {
    const LateralPath& path = rows_[static_cast<std::size_t>(row)];
    const double cos_max = std::cos(o_.max_tilt_deg * M_PI / 180.0);
    const double end = path.reach_m(side), step = 0.002;
    for (double s = 0.0; s <= end; s += step)
      if (normal_at_(path.at(side, s)).y() < cos_max) return std::max(0.0, s - step);
    return end;
  }

  RibDelineation run() {
    r_.strategy = o_.strategy;
    for (std::size_t i = 0; i < rows_.size(); ++i) {
      RowResult row;
      row.row = static_cast<int>(i);
      row.leg = rows_[i].leg();
      row.centre = rows_[i].centre();
      r_.rows.push_back(row);
    }
    const int first_soft = centre_phase();
    if (first_soft < 0) return finish();
    r_.start = rows_[static_cast<std::size_t>(first_soft)].centre();
    side_phase(first_soft);
    r_.complete = !budget_exhausted_;
    return finish();
  }

 private:
  // --- measurements ---------------------------------------------------------------------
  bool budget_left() {
    if (r_.probe_count < o_.max_probes) return true;
    if (!budget_exhausted_) r_.notes.push_back("probe budget of " + std::to_string(o_.max_probes) + " touches spent");
    budget_exhausted_ = true;
    return false;
  }

  double threshold() const { return o_.ratio * *r_.k_rib; }

  // Touch row `row` at `offset` toward `side`; returns the record (its class decided by the
  // current rib threshold, or kFailed).
  const ProbeRecord& touch(int row, Side side, double offset) {
    const LateralPath& path = rows_[static_cast<std::size_t>(row)];
    ProbeRecord rec;
    rec.index = static_cast<int>(r_.measurements.size());
    rec.row = row;
    rec.leg = path.leg();
    rec.side = side;
    rec.offset_m = side == Side::kCentre ? 0.0 : offset;
    rec.position = side == Side::kCentre ? path.centre() : path.at(side, offset);
    rec.normal = normal_at_(rec.position);
    // The array (or the touch tip's reference axis) along the path.
    rec.measurement = probe_(rec.position, rec.normal, path.direction(side, offset));
    ++r_.probe_count;
    r_.probing_time_s += rec.measurement.duration_s;
    if (!rec.measurement.ok()) {
      rec.cls = PointClass::kFailed;
      ++r_.failed_count;
    } else if (!r_.k_rib) {
      rec.cls = PointClass::kRib;  // the sternum: the rib reference by definition
    } else {
      rec.cls = rec.measurement.stiffness_N_per_m >= threshold() ? PointClass::kRib : PointClass::kSoft;
    }
    r_.measurements.push_back(rec);
    return r_.measurements.back();
  }

  // --- centre line: sternum first, until soft tissue ---------------------------------------
  int centre_phase() {
    double rib_sum = 0.0;
    int rib_n = 0;
    for (std::size_t i = 0; i < rows_.size(); ++i) {
      if (!budget_left()) return -1;
      const ProbeRecord& rec = touch(static_cast<int>(i), Side::kCentre, 0.0);
      RowResult& row = r_.rows[i];
      row.centre_class = rec.cls;
      if (rec.cls == PointClass::kFailed) {
        r_.notes.push_back("row " + std::to_string(i) + ": centre touch failed (" +
                           to_string(rec.measurement.status) + ": " + rec.measurement.detail +
                           "); row skipped");
        continue;
      }
      k_lowest_ = std::min(k_lowest_, rec.measurement.stiffness_N_per_m);
      if (rec.cls == PointClass::kRib) {
        rib_sum += rec.measurement.stiffness_N_per_m;
        ++rib_n;
        r_.k_rib = rib_sum / rib_n;
        continue;
      }
      r_.k_soft = rec.measurement.stiffness_N_per_m;
      centre_k_ = *r_.k_soft;
      k_lowest_ = std::min(k_lowest_, centre_k_);
      return static_cast<int>(i);
    }
    r_.notes.push_back(r_.k_rib ? "every centre point read as rib: no soft tissue along the centre line"
                                : "no centre point could be measured");
    return -1;
  }

  // --- sides ------------------------------------------------------------------------------
  struct SideState {
    bool done = false;
    std::vector<double> offsets;  // boundary offsets of earlier rows
    // bisect: (row, offset) of every earlier boundary, and of the best estimate a failed row's
    // touches gave, for predicting the next row.
    std::vector<std::pair<int, double>> trend;
    double hint = -1.0;  // set by a failed bisect search: its estimate of the boundary
  };

  void side_phase(int first_soft) {
    SideState left, right;
    // Both sides start underneath the first soft centre (offset 0), where the listing puts
    // b_l and b_r.
    left.offsets.push_back(0.0);
    right.offsets.push_back(0.0);
    left.trend.emplace_back(first_soft, 0.0);
    right.trend.emplace_back(first_soft, 0.0);
    for (int i = first_soft + 1; i < static_cast<int>(rows_.size()); ++i) {
      RowResult& row = r_.rows[static_cast<std::size_t>(i)];
      if (row.centre_class && *row.centre_class == PointClass::kFailed) continue;
      if (left.done && right.done) break;
      for (Side side : {Side::kLeft, Side::kRight}) {
        SideState& st = side == Side::kLeft ? left : right;
        RowSide& rs = side == Side::kLeft ? row.left : row.right;
        if (st.done) continue;
        if (!budget_left()) return;
        const double other = side == Side::kRight && row.left.status == RowSide::Status::kBoundary
                                 ? row.left.boundary_offset_m
                                 : kNaN;
        const int before = r_.probe_count;
        if (o_.strategy == Strategy::kPaper)
          search_paper(i, side, st, rs);
        else
          search_bisect(i, side, st, rs, other);
        rs.probes = r_.probe_count - before;
        const std::string where = "row " + std::to_string(i) + " " + to_string(side) + ": ";
        switch (rs.status) {
          case RowSide::Status::kBoundary:
            (side == Side::kLeft ? r_.left : r_.right).push_back(rs.boundary);
            st.offsets.push_back(rs.boundary_offset_m);
            st.trend.emplace_back(i, rs.boundary_offset_m);
            break;
          case RowSide::Status::kBorder:
            st.done = true;
            r_.notes.push_back(where + "lateral border reached without rib; this side is done");
            break;
          case RowSide::Status::kFailed:
            if (st.hint >= 0.0) st.trend.emplace_back(i, st.hint);
            st.hint = -1.0;
            r_.notes.push_back(where + rs.note + "; row skipped on this side");
            break;
          case RowSide::Status::kNotSearched: break;
        }
      }
    }
  }

  // The offset a side's search starts from: underneath the previous boundary point.
  static double previous_offset(const SideState& st) { return st.offsets.empty() ? 0.0 : st.offsets.back(); }

  bool failed(const ProbeRecord& rec, RowSide& rs) {
    if (rec.cls != PointClass::kFailed) return false;
    rs.status = RowSide::Status::kFailed;
    rs.note = "touch at " + mm(rec.offset_m) + " failed (" + to_string(rec.measurement.status) + ": " +
              rec.measurement.detail + ")";
    return true;
  }

  void set_boundary(int row, Side side, double soft, double rib, RowSide& rs) {
    rs.status = RowSide::Status::kBoundary;
    rs.soft_offset_m = soft;
    rs.rib_offset_m = rib;
    rs.boundary_offset_m = soft;  // the medial rib-adjacent point
    rs.boundary = rows_[static_cast<std::size_t>(row)].at(side, soft);
  }

  // Algorithm 2: fixed steps outward from underneath the previous boundary point.
  void search_paper(int row, Side side, const SideState& st, RowSide& rs) {
    const double reach = this->reach(row, side);
    double s = previous_offset(st);
    double last_soft = kNaN;
    for (;;) {
      if (s > reach + 1e-9) {
        rs.status = RowSide::Status::kBorder;
        return;
      }
      if (!budget_left()) return;
      const ProbeRecord& rec = touch(row, side, s);
      if (failed(rec, rs)) return;
      if (rec.cls == PointClass::kSoft) {
        last_soft = s;
        s += o_.step_m;
        continue;
      }
      // Rib. Normally the previous point was soft; if the very first one is rib, step toward
      // the centre until soft.
      if (!std::isnan(last_soft)) {
        set_boundary(row, side, last_soft, s, rs);
        return;
      }
      double rib = s;
      for (;;) {
        const double in = rib - o_.step_m;
        if (in < -1e-9) {
          rs.status = RowSide::Status::kFailed;
          rs.note = "rib all the way to the centre";
          return;
        }
        if (!budget_left()) return;
        const ProbeRecord& r2 = touch(row, side, std::max(in, 0.0));
        if (failed(r2, rs)) return;
        if (r2.cls == PointClass::kSoft) {
          set_boundary(row, side, std::max(in, 0.0), rib, rs);
          return;
        }
        rib = std::max(in, 0.0);
      }
    }
  }

  // Beyond the paper: predict the boundary from the rows above, bracket it by a doubling
  // search, bisect the bracket down to the resolution. The bracket is on the half-stiffness
  // level between the softest tissue touched so far and k_rib (the middle of the transition,
  // where a finite tip straddles the margin equally), not on the ratio test, which on a tip of
  // finite size fires only once most of the tip is on bone; the boundary point is the linear
  // interpolation of that level inside the final bracket. The level can only fall as softer
  // tissue is touched, so the bracket is rebuilt from all of the row's touches after each one.
  // Touches are still classed by the ratio test in the record.
  void search_bisect(int row, Side side, SideState& st, RowSide& rs, double other_side) {
    const LateralPath& path = rows_[static_cast<std::size_t>(row)];
    const double reach = this->reach(row, side);
    std::vector<std::pair<double, double>> seen;  // (offset, k) on this row and side
    // The prediction: the other side of this row when it is known (the rib cage is roughly
    // symmetric, and a measured neighbour beats an extrapolation: the costal arch flattens
    // toward the flanks, so a row-to-row trend overshoots), else the trend of the rows above
    // (the last row-to-row step, scaled by trend_damping), else underneath the boundary above.
    double first = kNaN;
    const auto& tr = st.trend;
    if (!std::isnan(other_side)) {
      first = other_side;
    } else if (tr.size() >= 2) {
      const auto [r1, b1] = tr.back();
      const auto [r0, b0] = tr[tr.size() - 2];
      first = b1 + o_.trend_damping * std::max(0.0, (b1 - b0) / (r1 - r0)) * (row - r1);
    } else if (!tr.empty()) {
      first = tr.back().second;
    }
    auto measure = [&](double s) -> bool {
      if (!budget_left()) return false;
      const ProbeRecord& rec = touch(row, side, s);
      if (failed(rec, rs)) return false;
      k_lowest_ = std::min(k_lowest_, rec.measurement.stiffness_N_per_m);
      seen.emplace_back(s, rec.measurement.stiffness_N_per_m);
      return true;
    };
    // A failed touch ends the search; what the row's touches said is kept for the rows below.
    auto fail_with_hint = [&]() {
      double best = -1.0;
      for (const auto& [o, k] : seen) best = std::max(best, o);
      st.hint = best;
    };
    if (!std::isnan(first)) {
      first = std::clamp(first, 0.0, reach);
      if (first > 1e-9 && !measure(first)) return fail_with_hint();
    }
    // From a prediction, small steps; without one (out from the centre), the paper's step.
    double h = std::isnan(first) || first <= 1e-9 ? o_.step_m : o_.bracket_step_m;
    for (;;) {
      const double level = 0.5 * (*r_.k_rib + k_lowest_);
      // hi: the innermost touch at or above the level; lo: the outermost below it, inside hi.
      double lo = kNaN, hi = kNaN, k_lo = 0.0, k_hi = 0.0;
      for (const auto& [o, k] : seen)
        if (k >= level && (std::isnan(hi) || o < hi)) hi = o, k_hi = k;
      for (const auto& [o, k] : seen)
        if (k < level && (std::isnan(hi) || o < hi) && (std::isnan(lo) || o > lo)) lo = o, k_lo = k;
      double next;
      if (std::isnan(hi)) {  // gallop outward
        const double from = std::isnan(lo) ? 0.0 : lo;
        if (from >= reach - 1e-9) {
          rs.status = RowSide::Status::kBorder;
          return;
        }
        // Close to the end of the path, touch the end itself: soft there is the border.
        next = reach - from <= 2.0 * h ? reach : from + h;
        h *= 2.0;
      } else if (std::isnan(lo)) {  // gallop inward
        if (hi <= 1e-9) {
          set_boundary(row, side, 0.0, 0.0, rs);  // above the level right at the centre
          return;
        }
        next = std::max(hi - h, 0.0);
        h *= 2.0;
      } else if (hi - lo > o_.resolution_m + 1e-9) {
        next = 0.5 * (lo + hi);
      } else {
        const double u = k_hi > k_lo ? std::clamp((level - k_lo) / (k_hi - k_lo), 0.0, 1.0) : 0.5;
        set_boundary(row, side, lo, hi, rs);
        rs.boundary_offset_m = lo + u * (hi - lo);
        rs.boundary = path.at(side, rs.boundary_offset_m);
        return;
      }
      if (!measure(next)) return fail_with_hint();
    }
  }

  RibDelineation finish() { return std::move(r_); }

  const std::vector<LateralPath>& rows_;
  const NormalAt& normal_at_;
  const StiffnessProber& probe_;
  RibDelineationOptions o_;
  RibDelineation r_;
  bool budget_exhausted_ = false;
  double k_lowest_ = std::numeric_limits<double>::infinity();  // softest touch so far
  double centre_k_ = 0.0;                                      // the first soft centre's stiffness
};

}  // namespace

RibDelineation delineate_ribs(const std::vector<LateralPath>& rows, const NormalAt& normal_at,
                              const StiffnessProber& probe, const RibDelineationOptions& o) {
  if (!(o.ratio > 0.0 && o.ratio <= 1.0)) throw InputError("--ratio", "must be in (0, 1]");
  if (!(o.max_tilt_deg > 0.0 && o.max_tilt_deg <= 90.0)) throw InputError("--max-tilt", "must be in (0, 90] degrees");
  if (!(o.step_m > 0.0) || !(o.resolution_m > 0.0) || !(o.bracket_step_m > 0.0))
    throw InputError("--step", "steps and resolution must be positive");
  if (o.max_probes < 1) throw InputError("--max-probes", "must be at least 1");
  if (rows.empty()) throw InputError("<rows>", "no lateral paths");
  return Delineator(rows, normal_at, probe, o).run();
}

}  // namespace robus::ribs
