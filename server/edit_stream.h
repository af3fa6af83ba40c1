// The Edit stream: one attached editor of a session. The reactor only moves messages; solving
// happens in Session's tasks and encoding on the solver pool.
//
// Flow: at most one write in flight, at most `credit_window` frames written but not yet
// acknowledged, and at most one solved state waiting (a newer one replaces it). So a slow
// reader never makes the server buffer frames; a reader that stops acknowledging is cut off
// after `max_lag_ms`.
//
// Locks: a Session's mutex may be held while taking a stream's, never the reverse (the stream
// calls into its session only after unlocking).
//
// Wire state: frames carry grid integers. A keyframe carries all of them; a delta carries the
// difference to the newest frame the client acknowledged (dense, or sparse: changed vertices
// only, whichever codes smaller). Every frame carries the checksum of the full state after
// it; the client echoes it in its Ack, and a mismatch makes the next frame a keyframe.
#pragma once

#include <grpcpp/grpcpp.h>

#include <deque>
#include <memory>
#include <mutex>

#include "deform/v1/deform.grpc.pb.h"
#include "io/frame_codec.h"
#include "linalg/worker_pool.h"
#include "server/options.h"
#include "server/service.h"
#include "server/session.h"

namespace deform::server {

class EditReactor;

/// Counters of one stream (and, summed, of the server).
struct StreamCounters {
  std::uint64_t keyframes = 0, dense = 0, sparse = 0;
  std::uint64_t bytes = 0;
  std::uint64_t checksum_mismatches = 0;
};

class EditStream : public std::enable_shared_from_this<EditStream> {
 public:
  EditStream(EditReactor* reactor, DeformationService& service);

  /// Hands the stream a newly solved state; it is encoded and written as soon as the flow
  /// allows (replacing any state still waiting). Called from solver tasks.
  void publish(std::shared_ptr<const SolvedState> state);
  /// Ends the stream with `status` (OK for a normal end). Idempotent; thread-safe.
  void finish(const Status& status);
  /// A solved state is waiting to be written: solving another one now would only replace it.
  bool backlogged();
  /// The stream is ending or ended: a solve for it may stop. Lock-free (polled by solves).
  bool closed() const { return closed_.load(std::memory_order_relaxed); }

  // --- used by the reactor ---
  /// Binds the stream to a session; with a resume point that matches the session's newest
  /// acknowledged frame, the first frame may be a delta. Returns whether it resumed.
  bool bind(std::shared_ptr<Session> session, v1::Codec codec, bool accept_parts,
            std::uint64_t resume_frame_id, std::uint64_t resume_checksum);
  /// Writes the `attached` message; must precede any frame.
  void write_first(v1::EditResponse message);
  const std::shared_ptr<Session>& session() const { return session_; }
  /// Applies a client acknowledgement (returns credit).
  void on_ack(std::uint64_t frame_id, std::uint64_t checksum);
  /// The next frame will be a keyframe.
  void force_keyframe();
  /// Starts the next read unless the stream is finishing; returns false if it is.
  bool start_read(v1::EditRequest* request);
  void on_write_done(bool ok);
  void on_done();

 private:
  struct Sent {
    std::uint64_t frame_id;
    std::shared_ptr<const GridState> q;
    std::uint64_t checksum;
    Clock::time_point written;
    Clock::time_point update_received;  // of the newest update the frame covers
    bool answers_update;                // not a refinement of one already answered
  };
  // Applies an ack; returns the frame to record as the session's resume point (q empty if
  // none). Holds mu_.
  AckedFrame ack_locked(std::uint64_t frame_id, std::uint64_t checksum);
  // Starts a drain on the pool if a state waits and the flow allows, or, with `here`, returns
  // true for the caller to run drain() itself once it has released mu_. Holds mu_.
  bool maybe_drain_locked(bool here = false);
  // Schedules a lag check for when the oldest unacknowledged frame gets too old. Holds mu_.
  void arm_lag_check_locked();
  void on_lag_timer();
  // Checks the lag of the oldest unacknowledged frame. Holds mu_; returns an error to finish with.
  Status check_lag_locked(Clock::time_point now) const;
  void drain();
  struct Bases {
    std::shared_ptr<const GridState> base, previous;  // newest and second-newest acknowledged
    std::uint64_t base_id = 0, previous_id = 0;
  };
  Status encode(const SolvedState& state, const Bases& bases, v1::EditResponse& out,
                v1::Frame::Kind* kind);

  DeformationService& service_;
  const StreamOptions options_;
  std::shared_ptr<Session> session_;  // set once by bind(), before any publish
  v1::Codec codec_ = v1::CODEC_DRACO;
  bool accept_parts_ = false;
  // Parts for `count` points or entries (1 = a single payload).
  int parts_for(std::size_t count) const;
  // Codes the parts of one frame concurrently; made on the first split frame. Used by one
  // drain at a time (drains are serialized by writing_).
  std::unique_ptr<WorkerPool> codec_pool_;
  WorkerPool* codec_pool(int parts);

  std::mutex mu_;
  EditReactor* reactor_;  // null once the reactor is done
  bool finishing_ = false;
  std::atomic<bool> closed_{false};  // finishing_, readable without mu_
  bool writing_ = false;             // a write is in flight or a frame is being encoded for one
  std::shared_ptr<const SolvedState> pending_;
  v1::EditResponse out_;  // the message being written; untouched until OnWriteDone
  std::deque<Sent> unacked_;
  std::shared_ptr<const GridState> base_;  // newest acknowledged state
  std::uint64_t base_id_ = 0;
  std::shared_ptr<const GridState> previous_;  // the acknowledged state before base_
  std::uint64_t previous_id_ = 0;
  bool need_keyframe_ = true;
  bool lag_check_scheduled_ = false;
  int predict_difference_ = -1;  // Draco predictor choice, made on the first keyframe
  StreamCounters counters_;
};

class EditReactor final : public grpc::ServerBidiReactor<v1::EditRequest, v1::EditResponse> {
 public:
  EditReactor(DeformationService& service, grpc::CallbackServerContext* context);

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  Status handle(const v1::EditRequest& request);
  Status handle_attach(const v1::Attach& attach);

  DeformationService& service_;
  grpc::CallbackServerContext* context_;
  DeformationService::CallGuard guard_;  // counts this stream in flight until OnDone
  std::shared_ptr<EditStream> stream_;
  v1::EditRequest request_;
  bool attached_ = false;
};

}  // namespace deform::server
