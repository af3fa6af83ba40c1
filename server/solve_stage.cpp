#include "server/solve_stage.h"

namespace deform::server {

const char* solve_stage_name(SolveStage s) {
  switch (s) {
    case SolveStage::Idle: return "idle";
    case SolveStage::Queued: return "queued";
    case SolveStage::QueuedRefine: return "queued-refine";
    case SolveStage::Running: return "running";
    case SolveStage::RunningStale: return "running-stale";
    case SolveStage::Held: return "held";
    case SolveStage::HeldRefine: return "held-refine";
  }
  return "?";
}

const char* solve_event_name(SolveEvent e) {
  switch (e) {
    case SolveEvent::TargetsChanged: return "targets-changed";
    case SolveEvent::TaskHeld: return "task-held";
    case SolveEvent::TaskStarted: return "task-started";
    case SolveEvent::TaskFinished: return "task-finished";
    case SolveEvent::TaskFinishedRefineNext: return "task-finished-refine-next";
    case SolveEvent::TaskFailed: return "task-failed";
    case SolveEvent::StreamReady: return "stream-ready";
    case SolveEvent::RefineDue: return "refine-due";
  }
  return "?";
}

bool has_task(SolveStage s) {
  return s == SolveStage::Queued || s == SolveStage::QueuedRefine || s == SolveStage::Running ||
         s == SolveStage::RunningStale;
}

std::optional<SolveTransition> next_stage(SolveStage from, SolveEvent event) {
  using S = SolveStage;
  using E = SolveEvent;
  auto stay = [from] { return SolveTransition{from, false}; };
  auto go = [](S next) { return SolveTransition{next, false}; };
  auto queue = [](S next) { return SolveTransition{next, true}; };
  switch (event) {
    case E::TargetsChanged:
      switch (from) {
        case S::Idle: return queue(S::Queued);
        case S::Queued: return stay();
        case S::QueuedRefine: return go(S::Queued);  // the queued task solves the new targets
        case S::Running:
        case S::RunningStale: return go(S::RunningStale);
        // A held stage has no task: queue one, which holds again if the stream still waits.
        case S::Held:
        case S::HeldRefine: return queue(S::Queued);
      }
      break;
    case E::TaskHeld:
      if (from == S::Queued) return go(S::Held);
      if (from == S::QueuedRefine) return go(S::HeldRefine);
      return std::nullopt;
    case E::TaskStarted:
      if (from == S::Queued || from == S::QueuedRefine) return go(S::Running);
      return std::nullopt;
    case E::TaskFinished:
      if (from == S::Running) return go(S::Idle);
      if (from == S::RunningStale) return queue(S::Queued);
      return std::nullopt;
    case E::TaskFinishedRefineNext:
      if (from == S::Running) return queue(S::QueuedRefine);
      if (from == S::RunningStale) return queue(S::Queued);  // new targets come first
      return std::nullopt;
    case E::TaskFailed:
      if (from == S::Running || from == S::RunningStale) return go(S::Idle);
      return std::nullopt;
    case E::StreamReady:
      if (from == S::Held) return queue(S::Queued);
      if (from == S::HeldRefine) return queue(S::QueuedRefine);
      return stay();
    case E::RefineDue:
      if (from == S::Idle) return queue(S::QueuedRefine);
      return stay();  // busy or held: that task or the stream's readiness carries on
  }
  return std::nullopt;
}

}  // namespace deform::server
