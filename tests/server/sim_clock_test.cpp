// The clock of a simulated session (server/sim_clock.h): every state x event pair against a
// table written out here, and the frame accounting (frames owed, late, dropped) on a clock
// driven with made-up wall times.
#include "server/sim_clock.h"

#include <gtest/gtest.h>

#include <optional>
#include <vector>

namespace deform::server {
namespace {

using S = ClockState;
using E = ClockEvent;
using std::chrono::milliseconds;

struct Row {
  S from;
  E event;
  std::optional<S> next;
};

const std::vector<Row> kTable = {
    {S::Detached, E::Attached, S::Running},
    {S::DetachedPaused, E::Attached, S::Paused},
    {S::Running, E::Attached, S::Running},  // a stream replacing another
    {S::Paused, E::Attached, S::Paused},
    {S::Detached, E::Detached, S::Detached},
    {S::DetachedPaused, E::Detached, S::DetachedPaused},
    {S::Running, E::Detached, S::Detached},
    {S::Paused, E::Detached, S::DetachedPaused},
    {S::Detached, E::Pause, std::nullopt},
    {S::DetachedPaused, E::Pause, std::nullopt},
    {S::Running, E::Pause, S::Paused},
    {S::Paused, E::Pause, S::Paused},
    {S::Detached, E::Resume, std::nullopt},
    {S::DetachedPaused, E::Resume, std::nullopt},
    {S::Running, E::Resume, S::Running},
    {S::Paused, E::Resume, S::Running},
    {S::Detached, E::Step, std::nullopt},
    {S::DetachedPaused, E::Step, std::nullopt},
    {S::Running, E::Step, S::Paused},
    {S::Paused, E::Step, S::Paused},
    {S::Detached, E::Reset, S::Detached},
    {S::DetachedPaused, E::Reset, S::DetachedPaused},
    {S::Running, E::Reset, S::Running},
    {S::Paused, E::Reset, S::Paused},
};

TEST(SimulationClock, EveryStateAndEventAsTheTableSays) {
  const std::vector<S> states = {S::Detached, S::DetachedPaused, S::Running, S::Paused};
  const std::vector<E> events = {E::Attached, E::Detached, E::Pause, E::Resume, E::Step, E::Reset};
  ASSERT_EQ(kTable.size(), states.size() * events.size());
  for (const Row& r : kTable) {
    EXPECT_EQ(next_clock_state(r.from, r.event), r.next)
        << clock_state_name(r.from) << " + " << clock_event_name(r.event);
  }
}

// Wall times computed two ways differ by nanoseconds of rounding.
::testing::AssertionResult same_time(SimulationClock::Clock::time_point a,
                                     SimulationClock::Clock::time_point b) {
  const auto d = a > b ? a - b : b - a;
  if (d < std::chrono::microseconds(1)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "they differ by " << std::chrono::duration<double, std::micro>(d).count() << " us";
}

class ClockAt : public ::testing::Test {
 protected:
  // 60 frames per simulated second at real time: a frame every 1/60 s of wall time.
  SimulationClock clock{{1.0 / 60, 1, 8}};
  SimulationClock::Clock::time_point t0{};
  SimulationClock::Clock::time_point at(double frames) const {
    return t0 + std::chrono::duration_cast<SimulationClock::Clock::duration>(
                    std::chrono::duration<double>(frames / 60.0));
  }
};

TEST_F(ClockAt, ARunningClockOwesOneFramePerPeriod) {
  ASSERT_TRUE(clock.on(E::Attached, at(0)));
  EXPECT_EQ(clock.take(at(0)).frames, 0);  // the attach frame: nothing due yet
  ASSERT_TRUE(clock.next_due());
  EXPECT_TRUE(same_time(*clock.next_due(), at(1)));
  for (int k = 1; k <= 5; ++k) {
    const StepPlan p = clock.take(at(k + 0.01));
    EXPECT_EQ(p.frames, 1) << k;
    EXPECT_NEAR(p.seconds, 1.0 / 60, 1e-15);
    EXPECT_NEAR(p.late_ms, 0.01 * 1000 / 60, 1e-5);
    EXPECT_NEAR(p.simulated, k / 60.0, 1e-12);
  }
  EXPECT_EQ(clock.frames_late(), 0u);
  EXPECT_EQ(clock.frames_dropped(), 0u);
}

TEST_F(ClockAt, ALateStepCatchesUpAndCountsTheFramesItMerged) {
  clock.on(E::Attached, at(0));
  EXPECT_EQ(clock.take(at(1)).frames, 1);
  // The next solve starts 3.5 periods later: frames 2, 3 and 4 are due; 2 of them came late.
  const StepPlan p = clock.take(at(4.5));
  EXPECT_EQ(p.frames, 3);
  EXPECT_NEAR(p.late_ms, 2.5 * 1000 / 60, 1e-5);
  EXPECT_EQ(p.late, 2u);
  EXPECT_EQ(clock.frames(), 4u);
  EXPECT_TRUE(same_time(*clock.next_due(), at(5)));
}

TEST_F(ClockAt, BeyondTheCatchUpLimitFramesAreDroppedAndTheClockFallsBehind) {
  clock.on(E::Attached, at(0));
  // 20 frames due at once, 8 integrated: 12 dropped, 7 late.
  const StepPlan p = clock.take(at(20));
  EXPECT_EQ(p.frames, 8);
  EXPECT_EQ(p.dropped, 12u);
  EXPECT_EQ(p.late, 7u);
  // Simulated time now lags real time by the dropped frames: the next frame is due one period on.
  EXPECT_TRUE(same_time(*clock.next_due(), at(21)));
  EXPECT_EQ(clock.take(at(21)).frames, 1);
  EXPECT_NEAR(clock.simulated_seconds(), 9.0 / 60, 1e-12);
}

TEST_F(ClockAt, PausedTimeIsNotOwedAndStepsAdvanceOneFrameEach) {
  clock.on(E::Attached, at(0));
  clock.take(at(1));
  ASSERT_TRUE(clock.on(E::Pause, at(1.5)));
  EXPECT_FALSE(clock.next_due());
  EXPECT_EQ(clock.take(at(100)).frames, 0);
  EXPECT_FALSE(clock.owed(at(100)));
  ASSERT_TRUE(clock.on(E::Step, at(100)));
  EXPECT_TRUE(clock.owed(at(100)));
  EXPECT_EQ(clock.take(at(100)).frames, 1);
  EXPECT_EQ(clock.take(at(101)).frames, 0);
  // Resume counts from now: the 100 paused periods are neither owed nor late.
  ASSERT_TRUE(clock.on(E::Resume, at(200)));
  EXPECT_EQ(clock.take(at(201)).frames, 1);
  EXPECT_EQ(clock.frames(), 3u);
  EXPECT_EQ(clock.frames_late(), 0u);
  EXPECT_EQ(clock.frames_dropped(), 0u);
  // A step while running pauses first.
  ASSERT_TRUE(clock.on(E::Step, at(201.5)));
  EXPECT_EQ(clock.state(), S::Paused);
  EXPECT_EQ(clock.take(at(300)).frames, 1);
}

TEST_F(ClockAt, ResetStartsTimeAgainAndDetachingStopsIt) {
  clock.on(E::Attached, at(0));
  clock.take(at(3));
  ASSERT_TRUE(clock.on(E::Reset, at(3.2)));
  EXPECT_EQ(clock.frames(), 0u);
  EXPECT_EQ(clock.take(at(3.3)).frames, 0);
  EXPECT_EQ(clock.take(at(4.3)).frames, 1);
  clock.on(E::Detached, at(5));
  EXPECT_EQ(clock.take(at(50)).frames, 0);
  EXPECT_FALSE(clock.on(E::Pause, at(50)));  // nothing to pause without a stream
  clock.on(E::Attached, at(60));
  EXPECT_EQ(clock.take(at(61)).frames, 1);
  EXPECT_EQ(clock.frames(), 2u);
}

TEST_F(ClockAt, TimeScaleShortensThePeriod) {
  clock.set_time_scale(2, at(0));  // two simulated seconds per wall second
  clock.on(E::Attached, at(0));
  EXPECT_EQ(clock.take(at(1)).frames, 2);  // one 60 Hz wall period: two frames due
  EXPECT_EQ(clock.frames_late(), 1u);
}

TEST_F(ClockAt, RestoredTimeContinuesPausedOrRunning) {
  clock.restore(90, /*paused=*/true);
  EXPECT_EQ(clock.state(), S::DetachedPaused);
  clock.on(E::Attached, at(0));
  EXPECT_EQ(clock.state(), S::Paused);
  EXPECT_NEAR(clock.simulated_seconds(), 1.5, 1e-12);
  clock.on(E::Resume, at(0));
  EXPECT_EQ(clock.take(at(1)).frames, 1);
  EXPECT_EQ(clock.frames(), 91u);
}

}  // namespace
}  // namespace deform::server
