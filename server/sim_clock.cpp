#include "server/sim_clock.h"

#include <algorithm>
#include <cmath>

namespace deform::server {

const char* clock_state_name(ClockState s) {
  switch (s) {
    case ClockState::Detached: return "detached";
    case ClockState::DetachedPaused: return "detached-paused";
    case ClockState::Running: return "running";
    case ClockState::Paused: return "paused";
  }
  return "?";
}

const char* clock_event_name(ClockEvent e) {
  switch (e) {
    case ClockEvent::Attached: return "attached";
    case ClockEvent::Detached: return "detached";
    case ClockEvent::Pause: return "pause";
    case ClockEvent::Resume: return "resume";
    case ClockEvent::Step: return "step";
    case ClockEvent::Reset: return "reset";
  }
  return "?";
}

std::optional<ClockState> next_clock_state(ClockState from, ClockEvent event) {
  using S = ClockState;
  const bool attached = from == S::Running || from == S::Paused;
  switch (event) {
    case ClockEvent::Attached:
      // A stream replacing another keeps the clock as it is.
      if (from == S::Detached) return S::Running;
      if (from == S::DetachedPaused) return S::Paused;
      return from;
    case ClockEvent::Detached:
      if (from == S::Running) return S::Detached;
      if (from == S::Paused) return S::DetachedPaused;
      return from;
    case ClockEvent::Pause:
    case ClockEvent::Step:
      if (!attached) return std::nullopt;
      return S::Paused;
    case ClockEvent::Resume:
      if (!attached) return std::nullopt;
      return S::Running;
    case ClockEvent::Reset: return from;
  }
  return std::nullopt;
}

SimulationClock::SimulationClock(Config config) : config_(config) {
  config_.frame_dt = config_.frame_dt > 0 ? config_.frame_dt : 1.0 / 60;
  config_.time_scale = config_.time_scale > 0 ? config_.time_scale : 1;
  config_.max_catchup = std::max(1, config_.max_catchup);
}

SimulationClock::Clock::duration SimulationClock::period() const {
  return std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(config_.frame_dt / config_.time_scale));
}

std::int64_t SimulationClock::due_frames(Clock::time_point now) const {
  if (state_ != ClockState::Running || now < origin_) return 0;
  const auto k = static_cast<std::int64_t>((now - origin_) / period());
  return k - static_cast<std::int64_t>(frames_ - run_base_);
}

void SimulationClock::start_run(Clock::time_point now) {
  origin_ = now;
  run_base_ = frames_;
}

bool SimulationClock::on(ClockEvent event, Clock::time_point now) {
  const std::optional<ClockState> next = next_clock_state(state_, event);
  if (!next) return false;
  const bool was_running = state_ == ClockState::Running;
  state_ = *next;
  switch (event) {
    case ClockEvent::Step: ++steps_owed_; break;
    case ClockEvent::Reset:
      frames_ = 0;
      steps_owed_ = 0;
      if (state_ == ClockState::Running) start_run(now);
      break;
    default:
      // Time runs from now on: frames due while detached or paused are not owed.
      if (state_ == ClockState::Running && !was_running) start_run(now);
      break;
  }
  return true;
}

StepPlan SimulationClock::take(Clock::time_point now) {
  StepPlan plan;
  std::int64_t due = due_frames(now);
  if (due > 0) {
    const Clock::time_point first_due =
        origin_ + period() * static_cast<std::int64_t>(frames_ - run_base_ + 1);
    plan.late_ms = std::chrono::duration<double, std::milli>(now - first_due).count();
    if (due > config_.max_catchup) {
      const std::int64_t skipped = due - config_.max_catchup;
      dropped_ += static_cast<std::uint64_t>(skipped);
      origin_ += period() * skipped;
      due = config_.max_catchup;
    }
    late_ += static_cast<std::uint64_t>(due - 1);
    plan.frames = static_cast<int>(due);
  }
  plan.frames += steps_owed_;
  steps_owed_ = 0;
  frames_ += static_cast<std::uint64_t>(plan.frames);
  plan.seconds = plan.frames * config_.frame_dt;
  plan.simulated = simulated_seconds();
  plan.late = late_;
  plan.dropped = dropped_;
  return plan;
}

std::optional<SimulationClock::Clock::time_point> SimulationClock::next_due() const {
  if (state_ != ClockState::Running) return std::nullopt;
  return origin_ + period() * static_cast<std::int64_t>(frames_ - run_base_ + 1);
}

bool SimulationClock::owed(Clock::time_point now) const {
  return steps_owed_ > 0 || due_frames(now) > 0;
}

void SimulationClock::set_time_scale(double time_scale, Clock::time_point now) {
  config_.time_scale = time_scale > 0 ? time_scale : 1;
  if (state_ == ClockState::Running) start_run(now);
}

void SimulationClock::restore(std::uint64_t frames, bool paused) {
  frames_ = frames;
  run_base_ = frames;
  steps_owed_ = 0;
  state_ = paused ? ClockState::DetachedPaused : ClockState::Detached;
}

}  // namespace deform::server
