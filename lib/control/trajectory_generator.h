#pragma once
// Jerk-limited online trajectory generator (OTG) for the 1 kHz controller.
//
// Every cycle the generator plans, per axis and from the current state (p, v, a), the
// time-optimal jerk-limited profile to the target state (p_t, v_t, a = 0) under
// |v| <= v_max, |a| <= a_max, |j| <= j_max, and advances the state by one cycle dt along it.
// Because the new state lies exactly on a continuous profile that respects the limits, the
// sampled trajectory respects them too, including the jerk as a finite difference
// |a_{k+1} - a_k| / dt <= j_max. When the remaining profile is shorter than one cycle the
// state lands exactly on the target (kFinished) and stays there.
//
// Profile family (per axis): phase A brings (v, a) to (v_p, 0) time-optimally (a jerk
// trapezoid/triangle of acceleration), then a cruise at v_p, then phase B brings (v_p, 0) to
// (v_t, 0). The peak velocity v_p is found by a bracketed root search (Illinois) on the
// travelled distance, warm-started from the previous cycle (usually one evaluation). For
// rest-to-rest moves this is the classic 7-segment time-optimal profile; in a few rare
// configurations with a non-zero initial acceleration the chosen profile has a double
// acceleration "hump" and is feasible but not strictly time-optimal.
// A target that jumps behind the current motion gives the minimal overshoot of a
// jerk-limited stop followed by the return.
//
// Synchronisation: none. Each axis is time-optimal independently (axes may arrive at
// different times). The caller can read remaining_time().
//
// Orientation: filter a rotation vector. Keep a fixed reference orientation R_ref (e.g. the
// orientation when the current goal was commanded, re-anchored only when the filter is at
// rest), feed target = log(R_ref^T R_goal) (Eigen::AngleAxisd -> angle * axis, a 3-vector)
// to a JerkLimitedFilter<3> whose state is r, and command R = R_ref * exp(r). Limits are then
// on the rotation-vector rates, which equal the angular rates up to O(|r|^2) for moderate
// |r| (< ~0.5 rad); for large reorientations re-anchor R_ref in steps.
// For the force command use JerkLimitedFilter<1> (or jerk_limited_step on one axis): the
// command is interpolated with bounded rate, rate change and jerk; saturation of the force
// value itself is the caller's clamp of the target.
//
// No heap allocation: the class holds only fixed-size Eigen vectors; update() allocates
// nothing. Inputs are validated: any NaN/inf -> kErrorNonFinite, non-positive limits or dt,
// or v_target != 0 (not supported yet) -> kErrorInvalidInput; on error the state is left unchanged.
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <type_traits>

namespace robus::control {

enum class OtgResult { kWorking, kFinished, kErrorInvalidInput, kErrorNonFinite };

const char* to_string(OtgResult r);

inline bool is_error(OtgResult r) {
  return r == OtgResult::kErrorInvalidInput || r == OtgResult::kErrorNonFinite;
}

struct AxisLimits {
  double v_max = 0.0;  // > 0
  double a_max = 0.0;  // > 0
  double j_max = 0.0;  // > 0
};

struct AxisState {
  double p = 0.0;
  double v = 0.0;
  double a = 0.0;
};

// Optional per-axis planner memory/diagnostics for jerk_limited_step.
struct AxisPlan {
  double peak_velocity = std::numeric_limits<double>::quiet_NaN();  // warm start (in/out)
  double duration = 0.0;  // remaining profile time after this step (s), 0 when finished
};

// Validate without stepping (kWorking when valid).
OtgResult validate_axis(double dt, const AxisLimits& limits, double target_p, double target_v,
                       const AxisState& state);

// One cycle of one axis: advances `state` by dt toward (target_p, target_v, 0).
// Returns kFinished when the state after the step equals the target state (p_t, v_t, 0)
// exactly, kWorking otherwise, or an error code (state untouched). `plan` may be null.
// NOT DONE: target_v must currently be 0 (anything else -> kErrorInvalidInput); the
// parameter is kept for the planned extension. Once supported, (p_t, v_t) is a fixed goal state; for a target that itself moves at v_t the caller
// should extrapolate p_t (e.g. by v_t * remaining time), otherwise the generator keeps a
// constant lag behind it.
OtgResult jerk_limited_step(double dt, const AxisLimits& limits, double target_p,
                          double target_v, AxisState& state, AxisPlan* plan = nullptr);

// Duration (s) of the time-optimal profile from `state` to (target_p, target_v, 0) of the
// same family jerk_limited_step follows; negative on invalid input.
double profile_duration(const AxisLimits& limits, double target_p, double target_v,
                       const AxisState& state);

// N-axis filter (N fixed at compile time; use N = 1 for a scalar such as the force command).
template <int N>
class JerkLimitedFilter {
 public:
  static_assert(N >= 1 && N <= 16, "JerkLimitedFilter: 1 <= N <= 16");
  using Vector = Eigen::Matrix<double, N, 1>;

  // dt: cycle time (s). An invalid dt leaves the filter unconfigured (update() refuses).
  explicit JerkLimitedFilter(double dt = 1e-3) { set_cycle_time(dt); }

  OtgResult set_cycle_time(double dt) {
    if (!std::isfinite(dt)) return OtgResult::kErrorNonFinite;
    if (!(dt > 0.0)) return OtgResult::kErrorInvalidInput;
    dt_ = dt;
    return OtgResult::kWorking;
  }

  OtgResult set_limits(const Vector& v_max, const Vector& a_max, const Vector& j_max) {
    if (!v_max.allFinite() || !a_max.allFinite() || !j_max.allFinite())
      return OtgResult::kErrorNonFinite;
    for (int i = 0; i < N; ++i)
      if (!(v_max[i] > 0.0) || !(a_max[i] > 0.0) || !(j_max[i] > 0.0))
        return OtgResult::kErrorInvalidInput;
    for (int i = 0; i < N; ++i) limits_[i] = AxisLimits{v_max[i], a_max[i], j_max[i]};
    limits_set_ = true;
    return OtgResult::kWorking;
  }

  // Set the current state (default: at rest).
  OtgResult reset(const Vector& p, const Vector& v = Vector::Zero(),
                  const Vector& a = Vector::Zero()) {
    if (!p.allFinite() || !v.allFinite() || !a.allFinite()) return OtgResult::kErrorNonFinite;
    p_ = p;
    v_ = v;
    a_ = a;
    for (int i = 0; i < N; ++i) plan_[i] = AxisPlan{};
    return OtgResult::kWorking;
  }

  // One cycle toward a stationary target.
  OtgResult update(const Vector& target_p) { return update(target_p, Vector::Zero()); }

  // One cycle toward (target_p, target_v, a = 0). kFinished when all axes are on target.
  OtgResult update(const Vector& target_p, const Vector& target_v) {
    if (!std::isfinite(dt_) || !limits_set_) return OtgResult::kErrorInvalidInput;
    if (!target_p.allFinite() || !target_v.allFinite()) return OtgResult::kErrorNonFinite;
    // Validate everything first so that an error leaves every axis untouched.
    for (int i = 0; i < N; ++i) {
      const OtgResult r =
          validate_axis(dt_, limits_[i], target_p[i], target_v[i], AxisState{p_[i], v_[i], a_[i]});
      if (is_error(r)) return r;
    }
    bool finished = true;
    remaining_ = 0.0;
    for (int i = 0; i < N; ++i) {
      AxisState s{p_[i], v_[i], a_[i]};
      const OtgResult r = jerk_limited_step(dt_, limits_[i], target_p[i], target_v[i], s, &plan_[i]);
      if (is_error(r)) return r;  // not reachable after validation
      p_[i] = s.p;
      v_[i] = s.v;
      a_[i] = s.a;
      finished = finished && r == OtgResult::kFinished;
      if (plan_[i].duration > remaining_) remaining_ = plan_[i].duration;
    }
    return finished ? OtgResult::kFinished : OtgResult::kWorking;
  }

  // Scalar convenience (N == 1).
  template <int M = N, typename = std::enable_if_t<M == 1>>
  OtgResult update(double target_p, double target_v = 0.0) {
    return update(Vector::Constant(target_p), Vector::Constant(target_v));
  }

  const Vector& position() const { return p_; }
  const Vector& velocity() const { return v_; }
  const Vector& acceleration() const { return a_; }
  double cycle_time() const { return dt_; }
  // Longest remaining profile time over the axes after the last update (s).
  double remaining_time() const { return remaining_; }
  const AxisLimits& limits(int axis) const { return limits_[axis]; }

 private:
  double dt_ = std::numeric_limits<double>::quiet_NaN();
  bool limits_set_ = false;
  AxisLimits limits_[N];
  AxisPlan plan_[N];
  Vector p_ = Vector::Zero();
  Vector v_ = Vector::Zero();
  Vector a_ = Vector::Zero();
  double remaining_ = 0.0;
};

}  // namespace robus::control
