#include "nodes/farm_node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "common/check.h"

namespace mpog::nodes {

void validate(const FarmParams& p, int num_cars) {
  MPOG_THROW_UNLESS(p.car >= 0 && p.car < num_cars,
                    "car must be in [0, " << num_cars - 1 << "], got " << p.car);
  MPOG_THROW_UNLESS(std::isfinite(p.beta) && p.beta > 0, "beta must be > 0, got " << p.beta);
  MPOG_THROW_UNLESS(std::isfinite(p.base_age_s) && p.base_age_s >= 0,
                    "base_age_s must be >= 0, got " << p.base_age_s);
  MPOG_THROW_UNLESS(std::isfinite(p.status_timeout_s) && p.status_timeout_s > 0,
                    "status_timeout_s must be > 0, got " << p.status_timeout_s);
  MPOG_THROW_UNLESS(
      p.first_solve_iterations_per_tick >= 0,
      "first_solve_iterations_per_tick must be >= 0, got " << p.first_solve_iterations_per_tick);
  MPOG_THROW_UNLESS(p.tick_iterations >= 0,
                    "tick_iterations must be >= 0, got " << p.tick_iterations);
}

namespace {
// The passing orders the car's strategy solves (throws for an unknown strategy id).
std::vector<int> farm_orders(const ModeTable& table, int num_cars, const FarmParams& f) {
  validate(f, num_cars);
  return strategy(f.strategy).orders(table, f.car);
}
}  // namespace

template <int N>
FarmNode<N>::FarmNode(const CarProblem<N>* problem, const FarmParams& params, ThreadPool* pool)
    : problem_(problem),
      params_(params),
      game_(problem->game()),
      init_(&problem->table(), &game_, &problem->params(),
            farm_orders(problem->table(), N, params)),
      solver_(
          &game_, &init_,
          [&] {
            ModeOptions o = problem->mode_options(params.beta);
            o.num_modes = init_.num_modes();
            o.spread_first_solves = params.spread_first_solves;
            o.first_solve_iterations_per_solve = params.first_solve_iterations_per_tick;
            o.iterations_per_tick = params.tick_iterations;
            MPOG_THROW_UNLESS(
                params.tick_iterations == 0 || params.tick_iterations >= init_.num_modes(),
                "tick_iterations must be 0 or at least the car's number of modes ("
                    << init_.num_modes() << "), got " << params.tick_iterations);
            return o;
          }(),
          pool) {
  modes_.car_id = static_cast<uint8_t>(params.car);
  modes_.strategy = static_cast<uint8_t>(params.strategy);
  modes_.dt_s = problem->game().params().bicycle.dt_s;
  modes_.beta = params.beta;
  size_game_modes(solver_.num_modes(), N, problem->game().horizon(), &modes_);
}

template <int N>
void FarmNode<N>::log_drop(int64_t now_ns, SampleCheck c) {
  uint64_t suppressed = 0;
  if (drop_log_.allow(now_ns, &suppressed)) {
    spdlog::warn("dropped a VehicleState sample: {}; {} more dropped since the last message",
                 to_string(c), suppressed);
  }
}

template <int N>
bool FarmNode<N>::on_state(const VehicleState& s, int64_t now_ns) {
  const SampleCheck c = check_vehicle_state(s, N);
  if (c != SampleCheck::kOk) {
    ++bad_states_;
    log_drop(now_ns, c);
    return false;
  }
  const int k = s.car_id;
  if (has_latest_[k] && s.stamp_ns <= latest_[k].stamp_ns) return false;
  latest_[k] = s;
  has_latest_[k] = true;
  // The joint state is stamped by its oldest car's sample.
  int64_t t = INT64_MAX;
  for (int i = 0; i < N; ++i) {
    if (!has_latest_[static_cast<std::size_t>(i)]) return true;
    t = std::min(t, latest_[static_cast<std::size_t>(i)].stamp_ns);
  }
  if (t <= last_joint_ns_) return true;
  Joint& j = history_[static_cast<std::size_t>(history_next_)];
  j.t_ns = t;
  for (int i = 0; i < N; ++i) {
    j.x.template segment<car::kStateDim>(D::state_offset(i)) =
        to_car_state(latest_[static_cast<std::size_t>(i)]);
  }
  history_next_ = (history_next_ + 1) % kHistory;
  history_count_ = std::min(history_count_ + 1, kHistory);
  last_joint_ns_ = t;
  return true;
}

template <int N>
bool FarmNode<N>::on_status(const TrackerStatus& s, int64_t now_ns) {
  if (s.car_id == params_.car || s.car_id >= N) return false;
  peers_[s.car_id].on_status(s, now_ns);
  return true;
}

template <int N>
void FarmNode<N>::update_fixed(int64_t now_ns) {
  bool changed = false;
  for (int k = 0; k < N; ++k) {
    if (k == params_.car) continue;
    const PeerStop& peer = peers_[static_cast<std::size_t>(k)];
    const bool silent = peer.silent(now_ns, params_.status_timeout_s);
    const bool fixed = params_.fix_stopped_cars && peer.stopped(now_ns, params_.status_timeout_s);
    if (fixed == game_.fixed(k)) continue;
    game_.set_fixed(k, fixed);
    changed = true;
    if (fixed) {
      spdlog::warn("car {} is {}: solved as a fixed obstacle braking to a standstill", k,
                   silent ? "silent (no tracker status)" : "stopped by its own stack");
    } else {
      spdlog::info("car {} drives again: solved as a player", k);
    }
  }
  if (changed) solver_.reset();  // a different game: the warm starts do not carry over
}

template <int N>
bool FarmNode<N>::tick(int64_t now_ns, const Clock& clock) {
  if (history_count_ == 0) return false;
  update_fixed(now_ns);
  // The newest joint state at least base_age_s older than the newest one (or the oldest kept).
  const int64_t limit = last_joint_ns_ - static_cast<int64_t>(params_.base_age_s * 1e9);
  const Joint* base = nullptr;
  for (int n = 0; n < history_count_; ++n) {
    const Joint& j =
        history_[static_cast<std::size_t>((history_next_ - 1 - n + kHistory) % kHistory)];
    base = &j;
    if (j.t_ns <= limit) break;
  }
  // Nothing newer to solve from (a spread first solve goes on from the same state).
  if (solved_once_ && base->t_ns <= base_ns_ && !solver_.first_solves_pending()) return false;
  State x0 = base->x;
  project_onto_lanes(game_, &x0);
  const double dt_ns = game_.params().bicycle.dt_s * 1e9;
  const int shift =
      solved_once_
          ? static_cast<int>(std::llround(static_cast<double>(base->t_ns - base_ns_) / dt_ns))
          : 0;
  const int64_t t0 = clock.now_ns();
  solver_.solve(x0, shift);
  const int64_t t1 = clock.now_ns();
  solved_once_ = true;
  base_ns_ = base->t_ns;
  if (!solver_.every_mode_solved_once()) {
    ++pending_ticks_;
    return false;  // nothing to publish until every mode has its first solution
  }
  if (pending_ticks_ > 0) {
    spdlog::info("first solves spread over {} ticks: publishing the modes", pending_ticks_ + 1);
    pending_ticks_ = 0;
  }
  for (int z = 0; z < solver_.num_modes(); ++z) {
    to_mode_solution<N>(solver_.mode(z), init_.order(z),
                        &modes_.modes[static_cast<std::size_t>(z)]);
  }
  modes_.stamp_ns = now_ns;
  modes_.seq = ++seq_;
  modes_.base_stamp_ns = base_ns_;
  modes_.solve_duration_ns = t1 - t0;
  modes_.fixed_agents = static_cast<uint8_t>(game_.fixed_mask());
  return true;
}

template class FarmNode<2>;
template class FarmNode<3>;
template class FarmNode<4>;

}  // namespace mpog::nodes
