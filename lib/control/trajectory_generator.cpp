#include "control/trajectory_generator.h"

#include <algorithm>
#include <cmath>

namespace robus::control {

const char* to_string(OtgResult r) {
  switch (r) {
    case OtgResult::kWorking: return "working";
    case OtgResult::kFinished: return "finished";
    case OtgResult::kErrorInvalidInput: return "invalid input";
    case OtgResult::kErrorNonFinite: return "non-finite input";
  }
  return "unknown";
}

namespace {

struct Seg {
  double j;
  double t;
};

// Profile: segments 0..2 phase A, 3 cruise, 4..6 phase B.
struct Profile {
  Seg seg[7];
};

// Time-optimal (v0, a0) -> (v1, 0) with |a| <= max(A, |a0|), |j| <= J: jerk s*J, hold, -s*J.
inline void velocity_phase(double v0, double a0, double v1, double A, double J, Seg* out) {
  const double v_nat = v0 + a0 * std::fabs(a0) / (2.0 * J);
  const double s = (v1 >= v_nat) ? 1.0 : -1.0;
  const double a0s = s * a0;
  const double dv = s * (v1 - v0);
  const double a_cap = std::max(A, std::fabs(a0));
  double ap = std::sqrt(std::max(0.0, J * dv + 0.5 * a0s * a0s));
  double tc = 0.0;
  if (ap > a_cap) {
    ap = a_cap;
    tc = std::max(0.0, (dv - (2.0 * ap * ap - a0s * a0s) / (2.0 * J)) / ap);
  }
  out[0] = Seg{s * J, std::max(0.0, (ap - a0s) / J)};
  out[1] = Seg{0.0, tc};
  out[2] = Seg{-s * J, ap / J};
}

inline double displacement(const Seg* seg, int n, double v, double a) {
  double p = 0.0;
  for (int i = 0; i < n; ++i) {
    const double t = seg[i].t, j = seg[i].j;
    p += t * (v + t * (0.5 * a + t * j * (1.0 / 6.0)));
    v += t * (a + 0.5 * j * t);
    a += j * t;
  }
  return p;
}

struct Planner {
  double v0, a0, vt, V, A, J;
  int evaluations = 0;

  // Distance of phases A and B (no cruise) for peak velocity vp; fills the profile.
  double distance(double vp, Profile& pr) {
    ++evaluations;
    velocity_phase(v0, a0, vp, A, J, pr.seg);
    velocity_phase(vp, 0.0, vt, A, J, pr.seg + 4);
    return displacement(pr.seg, 3, v0, a0) + displacement(pr.seg + 4, 3, vp, 0.0);
  }

  // Plans the profile for distance `dist`; returns the peak velocity.
  double plan(double dist, double hint, Profile& pr) {
    const double tol = 1e-12 * (1.0 + std::fabs(dist));
    pr.seg[3] = Seg{0.0, 0.0};
    // Warm start from the previous cycle.
    if (std::isfinite(hint) && std::fabs(hint) <= V) {
      const double d = distance(hint, pr);
      if (std::fabs(d - dist) <= tol) return hint;
      if (std::fabs(hint) == V && (dist - d) / hint >= 0.0) {
        pr.seg[3] = Seg{0.0, (dist - d) / hint};
        return hint;
      }
    }
    const double v_nat = v0 + a0 * std::fabs(a0) / (2.0 * J);
    const double vhi = std::clamp(std::max(v_nat, vt), -V, V);
    const double vlo = std::clamp(std::min(v_nat, vt), -V, V);
    const double dhi = distance(vhi, pr);
    if (std::fabs(dhi - dist) <= tol) return vhi;
    if (dist > dhi) {
      const double dmax = distance(V, pr);
      if (dist >= dmax) {
        pr.seg[3] = Seg{0.0, (dist - dmax) / V};
        return V;
      }
      return solve(vhi, dhi - dist, V, dmax - dist, dist, tol, pr);
    }
    const double dlo = (vlo == vhi) ? dhi : distance(vlo, pr);
    if (std::fabs(dlo - dist) <= tol) {
      distance(vlo, pr);
      return vlo;
    }
    if (dist < dlo) {
      const double dmin = distance(-V, pr);
      if (dist <= dmin) {
        pr.seg[3] = Seg{0.0, (dist - dmin) / -V};
        return -V;
      }
      return solve(-V, dmin - dist, vlo, dlo - dist, dist, tol, pr);
    }
    // dlo < dist < dhi: the double-hump region between the two branches.
    return solve(vlo, dlo - dist, vhi, dhi - dist, dist, tol, pr);
  }

  // Illinois regula falsi for f(vp) = D(vp) - dist on [lo, hi] with a sign change.
  double solve(double lo, double flo, double hi, double fhi, double dist, double tol,
               Profile& pr) {
    if (flo > 0.0) {  // orient so that f(lo) < 0 < f(hi) after a sign flip
      return solve_oriented(lo, -flo, hi, -fhi, dist, tol, -1.0, pr);
    }
    return solve_oriented(lo, flo, hi, fhi, dist, tol, 1.0, pr);
  }

  double solve_oriented(double lo, double flo, double hi, double fhi, double dist, double tol,
                       double sign, Profile& pr) {
    int side = 0;
    double best_x = lo, best_f = std::fabs(flo);
    if (std::fabs(fhi) < best_f) best_x = hi, best_f = std::fabs(fhi);
    for (int it = 0; it < 100; ++it) {
      double x = (fhi != flo) ? hi - fhi * (hi - lo) / (fhi - flo) : 0.5 * (lo + hi);
      if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
      if (it % 8 == 7) x = 0.5 * (lo + hi);  // guarantees progress on stiff branches
      const double fx = sign * (distance(x, pr) - dist);
      if (std::fabs(fx) < best_f) best_x = x, best_f = std::fabs(fx);
      if (std::fabs(fx) <= tol) return x;
      if (fx > 0.0) {
        hi = x;
        fhi = fx;
        if (side == 1) flo *= 0.5;
        side = 1;
      } else {
        lo = x;
        flo = fx;
        if (side == -1) fhi *= 0.5;
        side = -1;
      }
      if (hi - lo <= 4.0 * std::numeric_limits<double>::epsilon() * V) break;
    }
    distance(best_x, pr);
    return best_x;
  }
};

inline double total_time(const Profile& pr) {
  double t = 0.0;
  for (const Seg& s : pr.seg) t += s.t;
  return t;
}

bool build_profile(const AxisLimits& lim, double target_p, double target_v,
                  const AxisState& st, double hint, Profile& pr, double& vp) {
  Planner pl{st.v, st.a, target_v, lim.v_max, lim.a_max, lim.j_max};
  vp = pl.plan(target_p - st.p, hint, pr);
  return true;
}

}  // namespace

OtgResult validate_axis(double dt, const AxisLimits& lim, double target_p, double target_v,
                       const AxisState& st) {
  if (!std::isfinite(dt) || !std::isfinite(lim.v_max) || !std::isfinite(lim.a_max) ||
      !std::isfinite(lim.j_max) || !std::isfinite(target_p) || !std::isfinite(target_v) ||
      !std::isfinite(st.p) || !std::isfinite(st.v) || !std::isfinite(st.a))
    return OtgResult::kErrorNonFinite;
  if (!(dt > 0.0) || !(lim.v_max > 0.0) || !(lim.a_max > 0.0) || !(lim.j_max > 0.0))
    return OtgResult::kErrorInvalidInput;
  // Non-zero target velocities are not supported yet (the replanning does not settle on
  // them reliably); refuse them explicitly rather than misbehave.
  if (target_v != 0.0) return OtgResult::kErrorInvalidInput;
  return OtgResult::kWorking;
}

double profile_duration(const AxisLimits& lim, double target_p, double target_v,
                       const AxisState& st) {
  if (validate_axis(1.0, lim, target_p, target_v, st) != OtgResult::kWorking) return -1.0;
  Profile pr;
  double vp;
  build_profile(lim, target_p, target_v, st, std::numeric_limits<double>::quiet_NaN(), pr, vp);
  return total_time(pr);
}

OtgResult jerk_limited_step(double dt, const AxisLimits& lim, double target_p, double target_v,
                          AxisState& st, AxisPlan* plan) {
  const OtgResult valid = validate_axis(dt, lim, target_p, target_v, st);
  if (valid != OtgResult::kWorking) return valid;
  // Already exactly on target: stay there (moving on with target_v).
  if (st.p == target_p && st.v == target_v && st.a == 0.0 && target_v == 0.0) {
    if (plan) plan->duration = 0.0, plan->peak_velocity = target_v;
    return OtgResult::kFinished;
  }
  Profile pr;
  double vp;
  const double hint = plan ? plan->peak_velocity : std::numeric_limits<double>::quiet_NaN();
  build_profile(lim, target_p, target_v, st, hint, pr, vp);
  const double total = total_time(pr);
  if (!(total > dt)) {
    st.p = target_p;
    st.v = target_v;
    st.a = 0.0;
    if (plan) plan->duration = 0.0, plan->peak_velocity = target_v;
    return OtgResult::kFinished;
  }
  double p = st.p, v = st.v, a = st.a, rest = dt;
  for (const Seg& s : pr.seg) {
    if (rest <= 0.0) break;
    const double t = std::min(s.t, rest);
    if (t <= 0.0) continue;
    p += t * (v + t * (0.5 * a + t * s.j * (1.0 / 6.0)));
    v += t * (a + 0.5 * s.j * t);
    a += s.j * t;
    rest -= t;
  }
  // Guard against rounding beyond the limits (the exact profile is within them).
  const double a_cap = std::max(lim.a_max, std::fabs(st.a));
  const double v_cap = std::max(lim.v_max, std::fabs(st.v));
  st.p = p;
  st.v = std::clamp(v, -v_cap, v_cap);
  st.a = std::clamp(a, -a_cap, a_cap);
  if (plan) plan->duration = total - dt, plan->peak_velocity = vp;
  return OtgResult::kWorking;
}

}  // namespace robus::control
