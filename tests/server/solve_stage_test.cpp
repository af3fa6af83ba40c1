// Every transition of the session's solve stage machine (server/solve_stage.h), each pair of
// stage and event written out once here, independently of the switch in solve_stage.cpp.
#include "server/solve_stage.h"

#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

namespace deform::server {
namespace {

using S = SolveStage;
using E = SolveEvent;

const std::vector<S> kStages = {S::Idle,         S::Queued, S::QueuedRefine, S::Running,
                                S::RunningStale, S::Held,   S::HeldRefine};
const std::vector<E> kEvents = {
    E::TargetsChanged,         E::TaskHeld,   E::TaskStarted, E::TaskFinished,
    E::TaskFinishedRefineNext, E::TaskFailed, E::StreamReady, E::RefineDue};

struct Row {
  S from;
  E event;
  std::optional<S> next;  // nullopt: the event cannot happen there
  bool queue = false;
};

// The expected machine, row by row.
const std::vector<Row> kTable = {
    // New targets: queue a task unless one is queued or running; a running one goes stale.
    {S::Idle, E::TargetsChanged, S::Queued, true},
    {S::Queued, E::TargetsChanged, S::Queued, false},
    {S::QueuedRefine, E::TargetsChanged, S::Queued, false},
    {S::Running, E::TargetsChanged, S::RunningStale, false},
    {S::RunningStale, E::TargetsChanged, S::RunningStale, false},
    {S::Held, E::TargetsChanged, S::Queued, true},
    {S::HeldRefine, E::TargetsChanged, S::Queued, true},
    // A queued task finds the stream backlogged.
    {S::Idle, E::TaskHeld, std::nullopt},
    {S::Queued, E::TaskHeld, S::Held, false},
    {S::QueuedRefine, E::TaskHeld, S::HeldRefine, false},
    {S::Running, E::TaskHeld, std::nullopt},
    {S::RunningStale, E::TaskHeld, std::nullopt},
    {S::Held, E::TaskHeld, std::nullopt},
    {S::HeldRefine, E::TaskHeld, std::nullopt},
    // A queued task starts solving.
    {S::Idle, E::TaskStarted, std::nullopt},
    {S::Queued, E::TaskStarted, S::Running, false},
    {S::QueuedRefine, E::TaskStarted, S::Running, false},
    {S::Running, E::TaskStarted, std::nullopt},
    {S::RunningStale, E::TaskStarted, std::nullopt},
    {S::Held, E::TaskStarted, std::nullopt},
    {S::HeldRefine, E::TaskStarted, std::nullopt},
    // A task finishes: idle, or the newer targets next.
    {S::Idle, E::TaskFinished, std::nullopt},
    {S::Queued, E::TaskFinished, std::nullopt},
    {S::QueuedRefine, E::TaskFinished, std::nullopt},
    {S::Running, E::TaskFinished, S::Idle, false},
    {S::RunningStale, E::TaskFinished, S::Queued, true},
    {S::Held, E::TaskFinished, std::nullopt},
    {S::HeldRefine, E::TaskFinished, std::nullopt},
    // A task finishes and wants to refine again at once; newer targets still come first.
    {S::Idle, E::TaskFinishedRefineNext, std::nullopt},
    {S::Queued, E::TaskFinishedRefineNext, std::nullopt},
    {S::QueuedRefine, E::TaskFinishedRefineNext, std::nullopt},
    {S::Running, E::TaskFinishedRefineNext, S::QueuedRefine, true},
    {S::RunningStale, E::TaskFinishedRefineNext, S::Queued, true},
    {S::Held, E::TaskFinishedRefineNext, std::nullopt},
    {S::HeldRefine, E::TaskFinishedRefineNext, std::nullopt},
    // A task fails (its stream was finished): nothing more until the next event.
    {S::Idle, E::TaskFailed, std::nullopt},
    {S::Queued, E::TaskFailed, std::nullopt},
    {S::QueuedRefine, E::TaskFailed, std::nullopt},
    {S::Running, E::TaskFailed, S::Idle, false},
    {S::RunningStale, E::TaskFailed, S::Idle, false},
    {S::Held, E::TaskFailed, std::nullopt},
    {S::HeldRefine, E::TaskFailed, std::nullopt},
    // The stream took its waiting frame: a held solve goes ahead.
    {S::Idle, E::StreamReady, S::Idle, false},
    {S::Queued, E::StreamReady, S::Queued, false},
    {S::QueuedRefine, E::StreamReady, S::QueuedRefine, false},
    {S::Running, E::StreamReady, S::Running, false},
    {S::RunningStale, E::StreamReady, S::RunningStale, false},
    {S::Held, E::StreamReady, S::Queued, true},
    {S::HeldRefine, E::StreamReady, S::QueuedRefine, true},
    // The refinement timer: only an idle session starts refining.
    {S::Idle, E::RefineDue, S::QueuedRefine, true},
    {S::Queued, E::RefineDue, S::Queued, false},
    {S::QueuedRefine, E::RefineDue, S::QueuedRefine, false},
    {S::Running, E::RefineDue, S::Running, false},
    {S::RunningStale, E::RefineDue, S::RunningStale, false},
    {S::Held, E::RefineDue, S::Held, false},
    {S::HeldRefine, E::RefineDue, S::HeldRefine, false},
};

TEST(SolveStage, TheTableCoversEveryStageAndEvent) {
  EXPECT_EQ(kTable.size(), kStages.size() * kEvents.size());
  for (S s : kStages) {
    for (E e : kEvents) {
      int rows = 0;
      for (const Row& r : kTable) rows += r.from == s && r.event == e;
      EXPECT_EQ(rows, 1) << solve_stage_name(s) << " / " << solve_event_name(e);
    }
  }
}

TEST(SolveStage, EveryTransitionIsTheTables) {
  for (const Row& r : kTable) {
    SCOPED_TRACE(std::string(solve_stage_name(r.from)) + " --" + solve_event_name(r.event) + "-->");
    const std::optional<SolveTransition> t = next_stage(r.from, r.event);
    ASSERT_EQ(t.has_value(), r.next.has_value());
    if (!t) continue;
    EXPECT_EQ(t->next, *r.next) << solve_stage_name(t->next);
    EXPECT_EQ(t->queue_task, r.queue);
  }
}

// Invariants that hold whatever the table says: a task is queued only when the stage moves to
// a queued one from a stage without a task (never two tasks for one session), and every stage
// with a task can end it.
TEST(SolveStage, AtMostOneTaskPerSession) {
  for (S s : kStages) {
    for (E e : kEvents) {
      const std::optional<SolveTransition> t = next_stage(s, e);
      if (!t || !t->queue_task) continue;
      EXPECT_TRUE(t->next == S::Queued || t->next == S::QueuedRefine) << solve_stage_name(s);
      // Queuing from a stage that has a task is allowed only when that task is ending.
      const bool ending = e == E::TaskFinished || e == E::TaskFinishedRefineNext;
      EXPECT_TRUE(!has_task(s) || ending) << solve_stage_name(s) << " / " << solve_event_name(e);
    }
  }
}

TEST(SolveStage, ADragThenLettingGo) {
  // Updates arrive while solving, the last solve does not converge, the refinement runs, a
  // slow stream holds one, and the session comes back to idle.
  S s = S::Idle;
  auto step = [&s](E e) {
    const std::optional<SolveTransition> t = next_stage(s, e);
    EXPECT_TRUE(t.has_value()) << solve_stage_name(s) << " / " << solve_event_name(e);
    if (t) s = t->next;
    return t ? t->queue_task : false;
  };
  EXPECT_TRUE(step(E::TargetsChanged));
  EXPECT_FALSE(step(E::TaskStarted));
  EXPECT_FALSE(step(E::TargetsChanged));
  EXPECT_EQ(s, S::RunningStale);
  EXPECT_TRUE(step(E::TaskFinished));
  EXPECT_EQ(s, S::Queued);
  EXPECT_FALSE(step(E::TaskStarted));
  EXPECT_FALSE(step(E::TaskFinished));
  EXPECT_EQ(s, S::Idle);
  EXPECT_TRUE(step(E::RefineDue));
  EXPECT_FALSE(step(E::TaskHeld));
  EXPECT_EQ(s, S::HeldRefine);
  EXPECT_TRUE(step(E::StreamReady));
  EXPECT_FALSE(step(E::TaskStarted));
  EXPECT_FALSE(step(E::TaskFinished));
  EXPECT_EQ(s, S::Idle);
}

TEST(SolveStage, NamesAreDistinct) {
  for (S a : kStages) {
    for (S b : kStages) {
      if (a != b) {
        EXPECT_STRNE(solve_stage_name(a), solve_stage_name(b));
      }
    }
  }
  for (E a : kEvents) {
    for (E b : kEvents) {
      if (a != b) {
        EXPECT_STRNE(solve_event_name(a), solve_event_name(b));
      }
    }
  }
}

}  // namespace
}  // namespace deform::server
