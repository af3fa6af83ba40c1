// The solve scheduling of one session as an explicit state machine.
//
// A session runs at most one solve task at a time. Whether a task is queued or running, what it
// is for (new targets, or refining unchanged ones) and whether it waits for a slow stream is one
// SolveStage; every change goes through next_stage(), which also says whether a task must be
// queued. Session holds the stage under its mutex and does what the transition says.
//
//   Idle ──targets──> Queued ──started──> Running ──finished──> Idle
//                       │  ^                 │  └──targets──> RunningStale ──finished──> Queued
//                  held │  │ stream ready    └──finished, not converged──> QueuedRefine
//                       v  │
//                      Held                  Idle ──refine due──> QueuedRefine (held: HeldRefine)
#pragma once

#include <optional>

namespace deform::server {

enum class SolveStage {
  Idle,          ///< no task; the newest targets are solved (or there is no stream to solve for)
  Queued,        ///< a task is queued for new targets
  QueuedRefine,  ///< a task is queued to refine the solved targets (iterative methods)
  Running,       ///< a task is solving; nothing newer arrived
  RunningStale,  ///< a task is solving and newer targets arrived: another solve follows it
  Held,          ///< new targets wait until the stream has written its waiting frame
  HeldRefine,    ///< a refinement waits until the stream has written its waiting frame
};

enum class SolveEvent {
  TargetsChanged,  ///< an update, new groups, an attach, a keyframe request
  TaskHeld,        ///< the queued task found the stream still holding an unsent frame
  TaskStarted,     ///< the queued task took the targets and solves them
  TaskFinished,    ///< the task is done; the targets it solved are final (converged or done)
  TaskFinishedRefineNext,  ///< the task is done; refine again right away
  TaskFailed,   ///< the task ended without a result (its stream was finished with the error)
  StreamReady,  ///< the stream took its waiting frame
  RefineDue,    ///< the refinement timer fired and nothing changed since it was armed
};

const char* solve_stage_name(SolveStage s);
const char* solve_event_name(SolveEvent e);

struct SolveTransition {
  SolveStage next;
  bool queue_task = false;  ///< the caller must queue one solve task
};

/// The one place the stage changes. Returns nothing for an event that cannot happen in `from`
/// (a task event without a task): a logic error the caller reports.
std::optional<SolveTransition> next_stage(SolveStage from, SolveEvent event);

/// A task is queued or running: the session's solver state is in use.
bool has_task(SolveStage s);

}  // namespace deform::server
