#include "client/viewer/script_runner.h"

#include <cstdio>
#include <nlohmann/json.hpp>

#include "io/io_detail.h"

namespace deform::view {

namespace {
// The longest `wait frames N` may take before the script fails.
constexpr std::chrono::seconds kFrameWaitTimeout{30};
// The overlay's figures as JSON, for scripts and tests to check.
Status write_stats(Viewer& viewer, const std::string& path) {
  RemoteSession* session = viewer.session();
  if (!session || !session->has_session()) return failed_precondition("no session");
  const StreamStats s = session->stats();
  const nlohmann::json j = {{"frames", s.frames},
                            {"refinement_frames", s.refinement_frames},
                            {"bytes", s.bytes},
                            {"latency_ms", s.latency_ms},
                            {"fps", s.fps},
                            {"bytes_per_frame", s.bytes_per_frame},
                            {"iterations", s.iterations},
                            {"energy", s.energy},
                            {"converged", s.converged},
                            {"refinement", s.refinement},
                            {"checksum_ok", s.checksum_ok},
                            {"sequence", s.sequence}};
  return detail::write_file_atomically(j.dump(2) + "\n", path);
}

}  // namespace

ScriptRunner::ScriptRunner(std::vector<ScriptCommand> commands, Viewer& viewer,
                           client::ConnectOptions base)
    : commands_(std::move(commands)), viewer_(viewer), base_(std::move(base)) {}

ScriptRunner::State ScriptRunner::step() {
  while (state_ == State::Running) {
    if (waiting_) {
      const ScriptCommand& c = commands_[next_ - 1];
      const auto now = client::Clock::now();
      if (c.kind == ScriptCommand::Kind::WaitFrames) {
        if (viewer_.frames_since_update() >= wait_frames_) {
          // Take the frame now: the commands that follow in this step (screenshot, save) must
          // see it, not the one the window loop pulled before the wait ended.
          viewer_.update();
          waiting_ = false;
          continue;
        }
        if (now >= wait_until_) {
          state_ = State::Failed;
          error_ = "script line " + std::to_string(c.line) + " '" + c.text + "': only " +
                   std::to_string(viewer_.frames_since_update()) + " of " +
                   std::to_string(wait_frames_) + " frames arrived in " +
                   std::to_string(kFrameWaitTimeout.count()) + " s";
          return state_;
        }
        return state_;
      }
      if (now < wait_until_) return state_;
      waiting_ = false;
      continue;
    }
    if (next_ >= commands_.size()) return state_ = State::Done;
    const ScriptCommand& c = commands_[next_++];
    std::fprintf(stderr, "deform-view: script line %d: %s\n", c.line, c.text.c_str());
    if (Status s = run(c); !s.is_ok()) {
      state_ = State::Failed;
      error_ = "script line " + std::to_string(c.line) + " '" + c.text + "': " + s.to_string();
    }
    // A window capture is of the frame drawn next: give it back to the window now.
    if (c.kind == ScriptCommand::Kind::WindowShot && state_ == State::Running) {
      if (next_ >= commands_.size()) state_ = State::Done;
      return state_;
    }
  }
  return state_;
}

Status ScriptRunner::run(const ScriptCommand& c) {
  using Kind = ScriptCommand::Kind;
  switch (c.kind) {
    case Kind::Load: return viewer_.load(c.arg);
    case Kind::Connect: {
      client::ConnectOptions o = base_;
      o.address = c.arg;
      return viewer_.connect(o);
    }
    case Kind::Method: return viewer_.set_method(c.arg);
    case Kind::Option: {
      const auto eq = c.arg.find('=');
      viewer_.set_option(c.arg.substr(0, eq), c.arg.substr(eq + 1));
      return Status::ok();
    }
    case Kind::View: viewer_.set_view(c.v[0], c.v[1]); return Status::ok();
    case Kind::SelectBox:
      viewer_.select_box(c.role, c.v[0], c.v[1], c.v[2], c.v[3]);
      return Status::ok();
    case Kind::SelectBrush:
      viewer_.select_brush(c.role, c.v[0], c.v[1], c.v[2]);
      return Status::ok();
    case Kind::SelectIds: viewer_.select_ids(c.role, c.ids); return Status::ok();
    case Kind::Clear: viewer_.clear(c.role); return Status::ok();
    case Kind::Drag: return viewer_.drag(c.v[0], c.v[1]);
    case Kind::Rotate: return viewer_.rotate(c.v[0]);
    case Kind::WaitMs:
      waiting_ = true;
      wait_until_ = client::Clock::now() + std::chrono::milliseconds(static_cast<long>(c.v[0]));
      return Status::ok();
    case Kind::WaitFrames:
      waiting_ = true;
      wait_frames_ = static_cast<std::uint64_t>(c.v[0]);
      wait_until_ = client::Clock::now() + kFrameWaitTimeout;
      return Status::ok();
    case Kind::Screenshot: return viewer_.screenshot(c.arg);
    case Kind::WindowShot:
      if (!capture_) return failed_precondition("no window to capture (headless)");
      return capture_(c.arg);
    case Kind::Save: return viewer_.save(c.arg);
    case Kind::Stats: return write_stats(viewer_, c.arg);
    case Kind::Quit: next_ = commands_.size(); return Status::ok();
  }
  return Status::ok();
}

}  // namespace deform::view
