// Robot model update for the 1 kHz operational-space controller: our MuJoCo-based update()
// (A, b, g, J, Jdot dq, pose, Lambda, mu, p, Jbar, N) against the same quantities from KDL
// (ChainDynParam + Jacobian + FK + JacDot solvers, then the same operational-space step), from
// the same URDF in the same run. Goal: ours at most half of KDL's time, p99 under 20 us.
//
// BM_Compare times each call (steady_clock), interleaving both implementations over the same
// joint states, and reports median / p99 of each and the ratio of the medians as counters.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <memory>
#include <random>
#include <stdexcept>
#include <vector>

#include "control/robot_model.h"
#include "control/unified_controller.h"

namespace {

using namespace robus::control;

const std::string kPanda = ROBUS_SOURCE_DIR "/examples/robots/panda_arm.urdf";

Eigen::Isometry3d probeTool() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0.0, 0.0, 0.12);
  return t;
}

const RobotModel& model() {
  static RobotModel m = RobotModel::from_urdf_file(kPanda, probeTool());
  return m;
}

std::vector<std::pair<Vector7d, Vector7d>> states() {
  std::mt19937 rng(7);
  std::vector<std::pair<Vector7d, Vector7d>> out(256);
  for (auto& [q, dq] : out) {
    for (int i = 0; i < kDof; ++i) {
      const auto& l = model().joint_limits()[i];
      q[i] = std::uniform_real_distribution<double>(l.lower + 0.1, l.upper - 0.1)(rng);
      dq[i] = std::uniform_real_distribution<double>(-l.velocity, l.velocity)(rng);
    }
  }
  return out;
}

// KDL computing the same quantities into a RobotData, then the shared operational-space step.
struct KdlModel {
  KDL::Chain chain;
  std::unique_ptr<KDL::ChainDynParam> dyn;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
  std::unique_ptr<KDL::ChainJntToJacDotSolver> jacdot;
  KDL::JntArray q{kDof}, dq{kDof}, c{kDof}, g{kDof};
  KDL::JntSpaceInertiaMatrix a{kDof};
  KDL::Jacobian j{kDof};
  KDL::Frame f;
  KDL::Twist jd;

  KdlModel() {
    KDL::Tree tree;
    if (!kdl_parser::treeFromFile(kPanda, tree)) throw std::runtime_error("kdl_parser failed");
    if (!tree.getChain(model().base_link(), model().tip_link(), chain)) {
      throw std::runtime_error("KDL getChain failed");
    }
    const Eigen::Isometry3d t = probeTool();
    const Eigen::Matrix3d& r = t.linear();
    chain.addSegment(KDL::Segment(
        "probe", KDL::Joint(KDL::Joint::None),
        KDL::Frame(KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0),
                                 r(2, 1), r(2, 2)),
                   KDL::Vector(t.translation().x(), t.translation().y(), t.translation().z()))));
    dyn = std::make_unique<KDL::ChainDynParam>(chain, KDL::Vector(0, 0, -9.81));
    jac = std::make_unique<KDL::ChainJntToJacSolver>(chain);
    fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(chain);
    jacdot = std::make_unique<KDL::ChainJntToJacDotSolver>(chain);
  }

  void update(RobotData& d, const Vector7d& qv, const Vector7d& dqv) {
    q.data = qv;
    dq.data = dqv;
    dyn->JntToMass(q, a);
    dyn->JntToCoriolis(q, dq, c);
    dyn->JntToGravity(q, g);
    jac->JntToJac(q, j);
    fk->JntToCart(q, f);
    jacdot->JntToJacDot(KDL::JntArrayVel(q, dq), jd);
    d.q = qv;
    d.dq = dqv;
    d.A = a.data;
    d.b = c.data;
    d.g = g.data;
    d.J = j.data;
    d.position = Eigen::Vector3d(f.p.x(), f.p.y(), f.p.z());
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) d.rotation(r, k) = f.M(r, k);
    d.Jdot_dq << jd.vel.x(), jd.vel.y(), jd.vel.z(), jd.rot.x(), jd.rot.y(), jd.rot.z();
    update_operational_space(model(), d);
  }
};

void BM_RobotModelUpdate(benchmark::State& state) {
  const auto s = states();
  RobotData d = model().make_data();
  std::size_t i = 0;
  for (auto _ : state) {
    update(model(), d, s[i].first, s[i].second);
    benchmark::DoNotOptimize(d.N.data());
    i = (i + 1) & 255;
  }
}
BENCHMARK(BM_RobotModelUpdate);

void BM_KdlUpdate(benchmark::State& state) {
  const auto s = states();
  KdlModel kdl;
  RobotData d = model().make_data();
  std::size_t i = 0;
  for (auto _ : state) {
    kdl.update(d, s[i].first, s[i].second);
    benchmark::DoNotOptimize(d.N.data());
    i = (i + 1) & 255;
  }
}
BENCHMARK(BM_KdlUpdate);

double percentile(std::vector<double>& v, double p) {
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

void BM_Compare(benchmark::State& state) {
  using clock = std::chrono::steady_clock;
  const auto s = states();
  KdlModel kdl;
  RobotData d = model().make_data(), dk = model().make_data();
  const std::size_t n = 20000;
  std::vector<double> ours, theirs;
  ours.reserve(n);
  theirs.reserve(n);
  for (auto _ : state) {
    ours.clear();
    theirs.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const auto& [q, dq] = s[i & 255];
      const auto t0 = clock::now();
      update(model(), d, q, dq);
      const auto t1 = clock::now();
      kdl.update(dk, q, dq);
      const auto t2 = clock::now();
      benchmark::DoNotOptimize(d.N.data());
      benchmark::DoNotOptimize(dk.N.data());
      ours.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      theirs.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
    }
  }
  // One whole control cycle: the model update plus the unified motion/force law.
  UnifiedController ctl;
  TaskGoal goal;
  goal.force_N = 15.0;
  const auto spec = contact_specification(Eigen::Vector3d(0, 0, -1));
  std::vector<double> cycle;
  cycle.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& [q, dq] = s[i & 255];
    const auto t0 = clock::now();
    update(model(), d, q, dq);
    const TaskState ts = task_state(d, q, dq, Eigen::Vector3d(0.1, 0.0, -14.0));
    const auto& out = ctl.compute(ts, goal, spec, 1e-3);
    benchmark::DoNotOptimize(out.torque.data());
    cycle.push_back(std::chrono::duration<double, std::micro>(clock::now() - t0).count());
  }
  state.counters["cycle_median_us"] = percentile(cycle, 0.5);
  state.counters["cycle_p99_us"] = percentile(cycle, 0.99);
  const double om = percentile(ours, 0.5), o99 = percentile(ours, 0.99);
  const double km = percentile(theirs, 0.5), k99 = percentile(theirs, 0.99);
  state.counters["ours_median_us"] = om;
  state.counters["ours_p99_us"] = o99;
  state.counters["kdl_median_us"] = km;
  state.counters["kdl_p99_us"] = k99;
  state.counters["ratio"] = om / km;
}
BENCHMARK(BM_Compare)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
