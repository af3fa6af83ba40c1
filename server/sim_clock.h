// The clock of a simulated session (a method driven by "time": shape_matching). While a stream
// is attached and the clock runs, the session steps by itself: a frame is due every
// `frame_dt / time_scale` seconds of wall time, and each solve integrates the whole frames of
// simulated time owed since the last one, so the simulation keeps real time (time_scale 1)
// whatever the solves' timing and however many frames the client takes.
//
//   Detached ──attached──> Running <──resume── Paused      (pause: Running -> Paused)
//      ^  │                  │  ^                 │  ^      (step: -> Paused, one frame owed)
//      │  └──detached────────┘  └─────────────────┘  │      (reset: same state, time 0)
//   DetachedPaused <──detached── Paused ──attached───┘
//
// Every state change goes through SimulationClock::on(); take() says what the next solve
// integrates and keeps the counters of frames that came late and frames dropped.
//
// Accounting: frame k (k = 1, 2, ...) of a run is due at origin + k * period. A solve taking
// place at wall time `now` integrates n = (frames due by now) - (frames integrated) frames in
// one interval (n = 0: nothing due yet, e.g. a keyframe request between two frames; the handles
// are put on their targets only). When n > 1, n - 1 frames were not delivered on their own:
// they count as late (the server or the client's frame writes could not keep up). At most
// `max_catchup` frames are integrated by one solve; frames owed beyond that are dropped: the
// simulation falls behind real time by that much (origin moves on) and says so.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>

namespace deform::server {

enum class ClockState {
  Detached,        ///< no stream: simulated time stands still
  DetachedPaused,  ///< no stream, paused when it detached (an attach resumes paused)
  Running,         ///< stepping by itself, one frame per period
  Paused,          ///< attached, stepping only on a step request
};

enum class ClockEvent {
  Attached,  ///< a stream attached
  Detached,  ///< the stream went away
  Pause,
  Resume,
  Step,   ///< advance exactly one frame (pausing first if running)
  Reset,  ///< simulated time back to 0 (the session puts the body at rest)
};

const char* clock_state_name(ClockState s);
const char* clock_event_name(ClockEvent e);

/// The one place a clock's state changes: the next state, or nothing for an event that does not
/// apply (a Pause while detached; the caller refuses it).
std::optional<ClockState> next_clock_state(ClockState from, ClockEvent event);

/// What the next solve of a simulated session integrates.
struct StepPlan {
  int frames = 0;          ///< whole frames of simulated time (0: none)
  double seconds = 0;      ///< frames * frame_dt
  double late_ms = 0;      ///< how long after the first of these frames was due the solve began
  double simulated = 0;    ///< simulated seconds after this solve
  std::uint64_t late = 0;  ///< counters after this solve (SimulationClock::frames_late...)
  std::uint64_t dropped = 0;
};

class SimulationClock {
 public:
  using Clock = std::chrono::steady_clock;

  struct Config {
    double frame_dt = 1.0 / 60;  ///< simulated seconds per frame (> 0)
    double time_scale = 1;       ///< simulated seconds per wall second (> 0): 1 = real time
    int max_catchup = 8;         ///< frames one solve integrates at most (>= 1)
  };

  explicit SimulationClock(Config config);

  ClockState state() const { return state_; }
  const Config& config() const { return config_; }
  /// Applies `event` at wall time `now`; false (and no change) when it does not apply.
  bool on(ClockEvent event, Clock::time_point now);
  /// Takes what the solve starting at `now` integrates (and counts it as integrated).
  StepPlan take(Clock::time_point now);
  /// Running: when the next frame is due; nothing otherwise.
  std::optional<Clock::time_point> next_due() const;
  /// Some simulated time is waiting to be integrated (a step request, or a frame due by `now`).
  bool owed(Clock::time_point now) const;

  double simulated_seconds() const { return static_cast<double>(frames_) * config_.frame_dt; }
  std::uint64_t frames() const { return frames_; }
  std::uint64_t frames_late() const { return late_; }
  std::uint64_t frames_dropped() const { return dropped_; }
  /// Sets simulated seconds per wall second (<= 0: 1); a running clock counts from `now` on.
  void set_time_scale(double time_scale, Clock::time_point now);
  /// Restores a snapshot's simulated time (whole frames) and pause.
  void restore(std::uint64_t frames, bool paused);

 private:
  Clock::duration period() const;
  // Frames due by `now` in the current run, beyond those integrated.
  std::int64_t due_frames(Clock::time_point now) const;
  void start_run(Clock::time_point now);

  Config config_;
  ClockState state_ = ClockState::Detached;
  Clock::time_point origin_{};  ///< a run's frame k is due at origin_ + k * period
  std::uint64_t frames_ = 0;    ///< frames integrated since the start (or the last reset)
  std::uint64_t run_base_ = 0;  ///< frames_ when the current run began
  int steps_owed_ = 0;          ///< frames asked for by Step
  std::uint64_t late_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace deform::server
