// The Z local Nash equilibria ("modes") of a potential game, solved concurrently on a persistent
// thread pool. Mode z starts cold from its own initialisation (merge: ego first / other first) and
// afterwards warm from its previous solution shifted forward. Around each converged nominal, the
// MaxEnt LQ feedback game gives that mode's Gaussian policies and value functions.
//
// Each mode owns its solver and workspaces and no task reads another's, so the results are the
// same whatever the thread count. A warm solve allocates nothing.
#pragma once

#include <algorithm>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "common/check.h"
#include "common/ilqr.h"
#include "common/lq_game.h"
#include "common/potential_game.h"
#include "common/thread_pool.h"

namespace mpog {

// Problem-specific knowledge of the modes: how to start each one and how to tell them apart.
template <class D>
class ModeInitializer {
 public:
  virtual ~ModeInitializer() = default;
  // Cold-start controls for mode z from x0 (already sized to the horizon).
  virtual void initialize(int z, const typename D::State& x0,
                          AlignedVector<typename D::Control>* u) const = 0;
  // Which mode a solved trajectory belongs to, or -1 when it belongs to none / cannot tell.
  virtual int classify(const Trajectory<D>& trajectory) const = 0;
  // Whether a solution started as mode z is still in mode z's basin (else it collapsed into
  // another equilibrium and is re-solved cold once).
  virtual bool matches(int z, const Trajectory<D>& trajectory) const {
    const int label = classify(trajectory);
    return label < 0 || label == z;
  }
  // Whether a solved trajectory may stand as a mode at all (the car games: no two cars in
  // contact along it). A mode that is not is reported invalid (ModeResult::admissible), unless
  // no valid mode is admissible (MultiModeSolver::solve).
  virtual bool admissible(const Trajectory<D>& /*trajectory*/) const { return true; }
  // Whether two modes' solutions are one equilibrium reached from two starts (the car games: the
  // cars' positions stay within a distance of each other); the later mode is then reported
  // invalid as a duplicate of the earlier (ModeResult::duplicate_of).
  virtual bool same_equilibrium(const Trajectory<D>& /*a*/, const Trajectory<D>& /*b*/) const {
    return false;
  }
  // Whether a solve that lands in another mode's basin may serve that mode when that mode's own
  // solve did not reach it (the modes are the basins, the starts only heuristics: the car games'
  // passing orders). The solver then swaps the two modes' solvers, warm starts included.
  virtual bool relabels() const { return false; }
};

struct ModeOptions {
  int num_modes = 2;
  double beta = 1.0;
  IlqrOptions ilqr;
  // A warm-started mode that lands in another mode's basin is re-solved once from its cold start.
  bool recover_collapsed_modes = true;
  // When that cold start lands there too, the mode does not exist from this state (e.g. one car
  // is already clearly ahead): it is reported invalid, and the next `recovery_cooldown` solves
  // skip the cold retry (their warm solve is still checked). A first (cold) solve that lands
  // outside its basin starts the same cooldown.
  int recovery_cooldown = 5;
  // Each further consecutive failed cold retry doubles the cooldown, up to this many solves (a
  // mode that has ceased to exist, e.g. after the merge, is rarely retried); a successful
  // retry or a distinct warm solve resets it.
  int recovery_cooldown_max = 40;
  // After a mode's first solve, each solve gives it at most this many iLQR iterations (0: up to
  // ilqr.max_iterations, no per-solve limit), so that no mode decides a farm tick's makespan:
  // - a warm solve that has not converged by then ends there (kMaxIterations) and is judged as
  //   any: its iterate is the mode while it stays in the mode's basin, and the next solve goes on
  //   from it;
  // - a cold re-solve (which costs as much as ten warm solves) that has not converged goes on at
  //   the next solve from its last iterate, shifted, until it converges or has used
  //   ilqr.max_iterations in all; the mode is invalid meanwhile (flagged `recovering`).
  int iterations_per_solve = 0;
  // With iterations_per_solve > 0: a mode's first solve (after construction or reset()) is spread
  // the same way, at most iterations_per_solve iterations per solve from its cold start, going on
  // from its last iterate, shifted, until it converges or has used ilqr.max_iterations; the mode is
  // invalid and `recovering` meanwhile (first_solves_pending()), and is then judged as a one-shot
  // first solve. A loop that must not overrun its period (the NE farm) never waits for a whole
  // cold solve. false: the first solve runs to its end in one solve.
  // A spread first solve in progress survives reset(): it goes on from its last iterate in the
  // new game, its iterations so far counting against ilqr.max_iterations, so every first solve
  // ends within max_iterations / iterations_per_solve shares however often the game changes.
  bool spread_first_solves = false;
  // With spread_first_solves: the iterations all modes' spread first solves get together in one
  // solve (0: no limit, but iterations_per_solve each), handed out before the modes are solved
  // (so the shares do not depend on the thread count): first to the spreads under way, then to
  // modes that have never ended a solve, then to the other cold starts, each in mode order, a
  // mode taking what it still needs of what is left (first solves that fit end at once). A
  // mode left without a share waits, invalid and recovering, for a later solve (its warm start
  // then shifts by every step since its last share). Bounds a tick of the cold phase (the start,
  // a reset) whatever the number of modes.
  int first_solve_iterations_per_solve = 0;
  // The iLQR iterations of one solve over every mode that goes on from a solution of its own: the
  // warm solves, the cold re-solves under way and the cold retries of collapsed modes (0: no
  // budget; each mode then takes up to iterations_per_solve, and a collapsed mode's retry runs at
  // once, outside any bound). When > 0 (at least num_modes), a solve runs in two phases, its
  // shares handed out in mode order from counts alone, so they do not depend on the thread count:
  // 1. the warm solves and re-solves under way split the budget evenly (at most
  //    iterations_per_solve each; an unconverged warm solve ends at its share and is judged as
  //    any);
  // 2. what they did not use goes to the retries: first those that have waited, then this
  //    solve's collapsed modes, each taking at most iterations_per_solve of what is left (a
  //    retry that does not finish goes on at the next solves, in phase 1). A retry left without
  //    a share waits for a later solve, its mode invalid and `recovering` meanwhile.
  // So a solve costs at most this many iterations besides the first solves (a one-shot first
  // solve, or the spreads' own budget above). The NE farm's key tick_iterations.
  int iterations_per_tick = 0;
};

template <class D>
struct ModeResult {
  SolveReport report;  // the iLQR solve of the potential
  LqStatus lq_status = LqStatus::kInvalidInput;
  bool warm = false;        // started from the previous solution
  bool recovered = false;   // a collapsed warm start was re-solved cold (this solve's share)
  bool recovering = false;  // that cold re-solve, or a spread first solve, is unfinished: it goes
                            // on at the next solve
  bool distinct = true;     // in its own basin (not a duplicate of another mode)
  int label = -1;           // classify() of the nominal
  bool admissible = true;   // ModeInitializer::admissible() of the nominal
  int duplicate_of = -1;    // the earlier mode this one's solution is the same equilibrium as
  bool relabelled = false;  // solved from another mode's start (ModeInitializer::relabels)
  bool retry_pending = false;  // its warm solve collapsed and the cold retry waits for a share of
                               // a later solve (ModeOptions::iterations_per_tick)
  bool valid = false;          // usable NE and a valid LQ game solution
  LqGameSolution<D> lq;        // nominal, policies, value functions
};

template <class D>
class MultiModeSolver {
 public:
  using State = typename D::State;

  // Throws std::invalid_argument for null arguments, num_modes < 1, beta <= 0, bad iLQR options.
  MultiModeSolver(const PotentialGame<D>* game, const ModeInitializer<D>* init,
                  const ModeOptions& options, ThreadPool* pool);

  int num_modes() const { return static_cast<int>(modes_.size()); }
  const ModeResult<D>& mode(int z) const { return modes_[z]->result; }
  const PotentialGame<D>& game() const { return *game_; }
  double beta() const { return options_.beta; }

  // Forget the warm starts and everything learnt from past solves (the retries' cooldowns, the
  // iLQR's regularisation): the next solve is a fresh solver's, except that a spread first solve
  // in progress goes on from its last iterate (ModeOptions::spread_first_solves).
  void reset() {
    for (auto& m : modes_) {
      m->retry_wait = -1;
      m->cooldown = 0;
      m->next_cooldown = options_.recovery_cooldown;
      m->ilqr.forget_regularization();
      if (m->first && m->recovery_left > 0) continue;
      m->has_previous = false;
      m->recovery_left = 0;
      m->first = false;
    }
  }

  // Solves every mode from x0. `shift_steps` is how many planner steps have passed since the last
  // solve (the warm start shifts by that much). Never throws; allocation-free once warm.
  void solve(const State& x0, int shift_steps, const Clock* clock = nullptr);

  // Solves one mode on the calling thread (what each pool task runs).
  void solve_mode(int z, const State& x0, int shift_steps, const Clock* clock);

  // Whether some mode's spread first solve (ModeOptions::spread_first_solves) is unfinished.
  bool first_solves_pending() const {
    for (const auto& m : modes_) {
      if (m->first && m->recovery_left > 0) return true;
    }
    return false;
  }
  // The iLQR iterations of the last solve over every mode except those that ran (a share of) a
  // first, cold solve: what ModeOptions::iterations_per_tick bounds.
  int last_iterations() const {
    int n = 0;
    for (const auto& m : modes_) n += m->first_solve ? 0 : m->spent;
    return n;
  }
  // Whether every mode has ended a solve since construction (reset() does not undo it): with
  // spread first solves, the first moment all modes have had a result of their own.
  bool every_mode_solved_once() const {
    for (const auto& m : modes_) {
      if (!m->solved_once) return false;
    }
    return true;
  }

 private:
  struct Mode {
    Mode(const PotentialGame<D>* game, const IlqrOptions& o, int T)
        : ilqr(&game->potential(), o), start(static_cast<size_t>(T)) {
      result.lq = LqGameSolution<D>(T);
    }
    IlqrSolver<D> ilqr;
    AlignedVector<typename D::Control> start;
    ModeResult<D> result;
    bool has_previous = false;
    int cooldown = 0;
    int next_cooldown = 0;     // the cooldown after the next failed retry
    int recovery_left = 0;     // > 0: a cold re-solve in progress with this many iterations left
    bool first = false;        // that cold solve is the mode's spread first solve
    bool solved_once = false;  // a solve of this mode has ended (every_mode_solved_once)
    // This solve's share of ModeOptions::first_solve_iterations_per_solve (-1: not a spread first
    // solve; 0: it waits), and the planner steps its iterate has missed while waiting.
    int share = -1;
    int waited_steps = 0;
    // This solve's share of ModeOptions::iterations_per_tick (0: none, not budgeted), and a retry
    // of a collapsed warm solve that waits for phase 2 (-1: none; else the solves it has waited).
    int tick_share = 0;
    int retry_wait = -1;
    int spent = 0;             // iterations this solve (last_iterations)
    bool first_solve = false;  // this solve ran (a share of) the mode's first solve
  };

  // Whether mode z's solve this time goes on from a solution of its own (phase 1 of
  // ModeOptions::iterations_per_tick).
  bool budgeted(const Mode& m) const {
    return m.share < 0 && m.retry_wait < 0 && m.has_previous && m.ilqr.has_solution() &&
           !(m.first && m.recovery_left > 0);
  }
  int per_solve_cap() const {
    return options_.iterations_per_solve > 0 ? options_.iterations_per_solve
                                             : options_.ilqr.max_iterations;
  }
  void hand_out_tick_shares();
  void run_retries(const State& x0, const Clock* clock);
  // What follows a mode's iterations: its judgement and, when usable, its LQ game (solve_mode's
  // end). `first`: they ended (a share of) the mode's first, cold solve.
  void finish_mode(int z, bool first);

  // Whether mode z's current solution is in mode z's own basin. A cold re-solve that used up its
  // iteration budget found no equilibrium in that basin from this state (still descending, e.g.
  // towards the other mode): no mode.
  bool own_basin(int z) const {
    const Mode& m = *modes_[z];
    const ModeResult<D>& r = m.result;
    return usable(r.report.status) && init_->matches(z, m.ilqr.solution()) &&
           !(r.recovered && r.report.status != SolveStatus::kConverged);
  }
  // Whether mode z's current solution is a valid mode z (after a relabelling swap).
  void judge(int z) {
    ModeResult<D>& r = modes_[z]->result;
    r.distinct = own_basin(z);
    r.valid = usable(r.report.status) && r.lq_status == LqStatus::kOk && r.distinct;
  }

  // A mode whose (re-)solve is unfinished or waits: not a mode until it ends (nor another mode's,
  // for the relabelling).
  static void not_a_mode_yet(ModeResult<D>* r) {
    r->recovering = true;
    r->label = -1;
    r->distinct = false;
    r->valid = false;
    r->lq_status = LqStatus::kInvalidInput;
  }
  void cold_start(int z, const State& x0, Mode* m) {
    init_->initialize(z, x0, &m->start);
    m->ilqr.set_initial_controls(m->start);
  }
  // One share of a cold (re-)solve that has `left` iterations left (see
  // ModeOptions::iterations_per_solve; a spread first solve's share m->share when that is set);
  // afterwards m->recovery_left > 0 if it is unfinished. `resume`: a later share, going on with
  // the regularisation the last one left.
  void recovery_share(const State& x0, const Clock* clock, int left, bool resume, Mode* m) {
    const int per_solve = m->share > 0        ? m->share
                          : m->tick_share > 0 ? m->tick_share
                                              : options_.iterations_per_solve;
    const int n = per_solve > 0 ? std::min(per_solve, left) : left;
    ModeResult<D>& r = m->result;
    r.report = m->ilqr.solve(x0, clock, n, resume);
    m->spent += r.report.iterations;
    r.recovered = true;
    m->recovery_left =
        r.report.status == SolveStatus::kMaxIterations ? left - r.report.iterations : 0;
  }

  const PotentialGame<D>* game_;
  const ModeInitializer<D>* init_;
  ModeOptions options_;
  ThreadPool* pool_;
  MaxEntLqGame<D> lq_;
  std::vector<std::unique_ptr<Mode>> modes_;
  std::vector<int> retries_;  // phase 2's modes (sized at construction: no allocation)
};

template <class D>
MultiModeSolver<D>::MultiModeSolver(const PotentialGame<D>* game, const ModeInitializer<D>* init,
                                    const ModeOptions& options, ThreadPool* pool)
    : game_(game), init_(init), options_(options), pool_(pool), lq_(game, options.beta) {
  MPOG_THROW_UNLESS(game != nullptr && init != nullptr && pool != nullptr,
                    "the mode solver needs a game, an initializer and a thread pool");
  MPOG_THROW_UNLESS(options.num_modes >= 1, "num_modes must be >= 1, got " << options.num_modes);
  MPOG_THROW_UNLESS(options.recovery_cooldown >= 0,
                    "recovery_cooldown must be >= 0, got " << options.recovery_cooldown);
  MPOG_THROW_UNLESS(
      options.recovery_cooldown_max >= options.recovery_cooldown,
      "recovery_cooldown_max must be >= recovery_cooldown, got " << options.recovery_cooldown_max);
  MPOG_THROW_UNLESS(options.iterations_per_solve >= 0,
                    "iterations_per_solve must be >= 0, got " << options.iterations_per_solve);
  MPOG_THROW_UNLESS(options.first_solve_iterations_per_solve >= 0,
                    "first_solve_iterations_per_solve must be >= 0, got "
                        << options.first_solve_iterations_per_solve);
  MPOG_THROW_UNLESS(
      options.iterations_per_tick == 0 || options.iterations_per_tick >= options.num_modes,
      "iterations_per_tick must be 0 or at least the number of modes ("
          << options.num_modes << "), got " << options.iterations_per_tick);
  const int T = game->horizon();
  for (int z = 0; z < options.num_modes; ++z) {
    modes_.push_back(std::make_unique<Mode>(game, options.ilqr, T));
    modes_.back()->next_cooldown = options.recovery_cooldown;
  }
  retries_.reserve(static_cast<std::size_t>(options.num_modes));
}

template <class D>
void MultiModeSolver<D>::hand_out_tick_shares() {
  int n = 0;
  for (auto& m : modes_) {
    m->tick_share = 0;
    if (budgeted(*m)) ++n;
  }
  if (n == 0) return;
  const int base = options_.iterations_per_tick / n;
  const int extra = options_.iterations_per_tick % n;
  int i = 0;
  for (auto& m : modes_) {
    if (!budgeted(*m)) continue;
    m->tick_share = std::min(per_solve_cap(), base + (i < extra ? 1 : 0));
    ++i;
  }
}

template <class D>
void MultiModeSolver<D>::run_retries(const State& x0, const Clock* clock) {
  int left = options_.iterations_per_tick;
  for (auto& m : modes_) {
    if (m->tick_share > 0) left -= m->result.report.iterations;  // phase 1's, this solve's
    if (m->retry_wait >= 0) m->tick_share = 0;
  }
  retries_.clear();
  // Those that have waited first, then this solve's collapsed modes, each in mode order.
  for (int rank = 0; rank < 2; ++rank) {
    for (int z = 0; z < num_modes(); ++z) {
      Mode& m = *modes_[static_cast<std::size_t>(z)];
      if (m.retry_wait < 0 || (m.retry_wait > 0) != (rank == 0)) continue;
      const int share = std::min(per_solve_cap(), std::max(left, 0));
      if (share == 0) continue;
      left -= share;
      m.tick_share = share;
      retries_.push_back(z);
    }
  }
  for (auto& m : modes_) {
    if (m->retry_wait >= 0 && m->tick_share == 0) ++m->retry_wait;  // waits for a later solve
  }
  pool_->parallel_for(static_cast<int>(retries_.size()), [&](int i) {
    const int z = retries_[static_cast<std::size_t>(i)];
    Mode& m = *modes_[static_cast<std::size_t>(z)];
    m.retry_wait = -1;
    m.result.retry_pending = false;
    cold_start(z, x0, &m);
    recovery_share(x0, clock, options_.ilqr.max_iterations, false, &m);
    finish_mode(z, false);
  });
}

template <class D>
void MultiModeSolver<D>::solve(const State& x0, int shift_steps, const Clock* clock) {
  if (options_.spread_first_solves && options_.iterations_per_solve > 0) {
    // The spread first solves' shares (ModeOptions::first_solve_iterations_per_solve), in mode
    // order within three ranks: first those under way (so each ends within its shares, resets or
    // not), then those of modes that have never ended a solve (so every mode gets a first
    // solution however often the game is reset), then the other cold starts.
    // With a budget a share is what is left of it (so cheap first solves, e.g. merge2's, end in
    // the first solve as one-shot ones do); without one, iterations_per_solve per mode.
    const int budget = options_.first_solve_iterations_per_solve;
    const int cap = budget > 0 ? budget : options_.iterations_per_solve;
    int left = budget > 0 ? budget : std::numeric_limits<int>::max();
    for (auto& m : modes_) m->share = -1;
    for (int rank = 0; rank < 3; ++rank) {
      for (auto& m : modes_) {
        const bool started = m->has_previous && m->ilqr.has_solution();
        int need = 0;
        if (rank == 0 && started && m->first && m->recovery_left > 0) {
          need = std::min(cap, m->recovery_left);
        } else if (rank > 0 && !started && (rank == 1) != m->solved_once) {
          need = std::min(cap, options_.ilqr.max_iterations);
        }
        if (need == 0) continue;
        m->share = std::min(need, left);
        left -= m->share;
      }
    }
  }
  const bool tick_budget = options_.iterations_per_tick > 0;
  if (tick_budget) hand_out_tick_shares();
  pool_->parallel_for(num_modes(), [&](int z) { solve_mode(z, x0, shift_steps, clock); });
  if (tick_budget) run_retries(x0, clock);
  if (init_->relabels()) {
    // A solution that reached mode y's basin from mode z's start serves y when y's own did not:
    // swap them. Only a solution that y's judgement takes (not a cold re-solve that used up its
    // iterations unconverged: own_basin) moves, so each swap gives one more mode its own solution
    // and this ends; before that rule, two such solutions in one basin could swap back and forth
    // for ever. The bound is a second guard.
    for (int z = 0; z < num_modes(); ++z) {
      for (int swaps = 0; swaps < num_modes(); ++swaps) {
        const ModeResult<D>& r = modes_[z]->result;
        const int y = r.label;
        if (r.distinct || y < 0 || y == z || !usable(r.report.status) ||
            (r.recovered && r.report.status != SolveStatus::kConverged) ||
            modes_[y]->result.distinct) {
          break;
        }
        std::swap(modes_[z], modes_[y]);
        modes_[y]->result.relabelled = true;
        // A re-solve in progress (or waiting) aimed at y's basin: it does not go on as z's.
        modes_[z]->recovery_left = 0;
        modes_[z]->retry_wait = -1;
        modes_[z]->result.retry_pending = false;
        modes_[z]->result.recovering = false;
        modes_[z]->solved_once = true;
        modes_[y]->solved_once = true;
        // y exists from this state: no cooldown carries over from the solve that found it.
        modes_[y]->cooldown = 0;
        modes_[y]->next_cooldown = options_.recovery_cooldown;
        judge(y);
        judge(z);
      }
    }
  }
  // After every mode is solved, in mode order (so the result does not depend on the threads): a
  // mode whose solution is inadmissible, or the same equilibrium as an earlier valid mode's, is
  // not a mode of its own. When no valid mode is admissible, contact is what every equilibrium
  // found from this state predicts (the cars are already too close for any order to part them):
  // they all stay valid, flagged inadmissible, rather than leave the planner nothing to act on at
  // the moment it matters most (their collision costs push the cars apart as far as they can).
  bool any_admissible = false;
  for (int z = 0; z < num_modes(); ++z) {
    ModeResult<D>& r = modes_[z]->result;
    r.duplicate_of = -1;
    if (!r.valid) continue;
    r.admissible = init_->admissible(r.lq.nominal);
    any_admissible = any_admissible || r.admissible;
  }
  for (int z = 0; z < num_modes(); ++z) {
    ModeResult<D>& r = modes_[z]->result;
    if (!r.valid) continue;
    if (!r.admissible && any_admissible) {
      r.valid = false;
      continue;
    }
    for (int y = 0; y < z; ++y) {
      const ModeResult<D>& earlier = modes_[y]->result;
      if (earlier.valid && init_->same_equilibrium(earlier.lq.nominal, r.lq.nominal)) {
        r.duplicate_of = y;
        r.valid = false;
        break;
      }
    }
  }
}

template <class D>
void MultiModeSolver<D>::solve_mode(int z, const State& x0, int shift_steps, const Clock* clock) {
  Mode& m = *modes_[z];
  ModeResult<D>& r = m.result;
  m.spent = 0;
  m.first_solve = false;
  if (m.retry_wait >= 0) return;  // a deferred retry: phase 2 (run_retries), its result as it was
  r.retry_pending = false;
  r.warm = m.has_previous && m.ilqr.has_solution();
  r.recovered = false;
  r.relabelled = false;
  r.admissible = true;
  r.duplicate_of = -1;
  bool first = false;  // this solve ends (a share of) the mode's first, cold solve
  if (m.share == 0) {
    // A spread first solve left without a share of this solve's budget: it waits (a mode not yet
    // started starts cold at a later solve, from that solve's state).
    m.waited_steps += shift_steps;
    if (!r.warm) {
      m.first = true;
      m.recovery_left = options_.ilqr.max_iterations;
    }
    r.report = SolveReport{};
    r.report.status = SolveStatus::kMaxIterations;
    not_a_mode_yet(&r);
    return;
  }
  if (m.recovery_left > 0 && r.warm) {
    // The unfinished cold (re-)solve goes on from its last iterate.
    m.ilqr.warm_start_from_solution(shift_steps + m.waited_steps);
    m.waited_steps = 0;
    recovery_share(x0, clock, m.recovery_left, true, &m);
    first = m.first;
  } else {
    m.waited_steps = 0;
    m.recovery_left = 0;
    m.first = false;
    if (r.warm) {
      m.ilqr.warm_start_from_solution(shift_steps);
    } else {
      cold_start(z, x0, &m);
    }
    if (!r.warm && options_.spread_first_solves && options_.iterations_per_solve > 0) {
      m.first = true;
      first = true;
      recovery_share(x0, clock, options_.ilqr.max_iterations, false, &m);
    } else {
      const int cap = m.tick_share > 0 ? m.tick_share : options_.iterations_per_solve;
      r.report = m.ilqr.solve(x0, clock, r.warm ? cap : 0);
      m.spent += r.report.iterations;
      r.label = usable(r.report.status) ? init_->classify(m.ilqr.solution()) : -1;
      const bool collapsed =
          r.warm && (!usable(r.report.status) || !init_->matches(z, m.ilqr.solution()));
      if (options_.recover_collapsed_modes && collapsed && m.cooldown == 0 &&
          options_.iterations_per_tick > 0) {
        // The retry waits for phase 2's share (run_retries); no mode meanwhile.
        m.retry_wait = 0;
        r.retry_pending = true;
        not_a_mode_yet(&r);
        m.has_previous = true;
        return;
      }
      if (options_.recover_collapsed_modes && collapsed && m.cooldown == 0) {
        cold_start(z, x0, &m);
        recovery_share(x0, clock, options_.ilqr.max_iterations, false, &m);
      } else if (m.cooldown > 0) {
        --m.cooldown;
      }
    }
  }
  m.first_solve = first || !r.warm;
  finish_mode(z, first);
}

template <class D>
void MultiModeSolver<D>::finish_mode(int z, bool first) {
  Mode& m = *modes_[z];
  ModeResult<D>& r = m.result;
  // A spread first solve is judged as the one-shot first solve it stands for, not as a re-solve.
  if (first) r.recovered = false;
  if (m.recovery_left > 0) {
    not_a_mode_yet(&r);
    m.has_previous = true;
    return;
  }
  r.recovering = false;
  m.solved_once = true;
  if (r.recovered || first) {
    r.label = usable(r.report.status) ? init_->classify(m.ilqr.solution()) : -1;
  }
  r.distinct = own_basin(z);
  // A cold solve that does not reach its own basin (a failed retry, or the first solve of an
  // order that does not exist from this state) starts the cooldown: the warm solves after it
  // skip the retry, which would start from the same kind of start.
  if ((r.recovered || first || !r.warm) && !r.distinct) {
    m.cooldown = m.next_cooldown;
    m.next_cooldown = std::min(2 * m.next_cooldown, options_.recovery_cooldown_max);
  } else if (r.distinct) {
    m.next_cooldown = options_.recovery_cooldown;
  }
  if (!usable(r.report.status)) {
    r.valid = false;
    r.lq_status = LqStatus::kInvalidInput;
    m.has_previous = m.ilqr.has_solution();
    return;
  }
  // The game pass takes the iLQR's Jacobians along the solution (the same values) when current.
  r.lq_status = lq_.solve(m.ilqr.solution(), &r.lq, false, m.ilqr.solution_linearization());
  r.valid = r.lq_status == LqStatus::kOk && r.distinct;
  m.has_previous = true;
}

}  // namespace mpog
