// Runs a parsed script against a Viewer, one step per UI frame: commands run back to back until
// one has to wait (`wait MS`, `wait frames N`), so the window keeps drawing and the server's
// frames keep arriving while the script waits, as they would for a person.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "client/viewer/script.h"
#include "client/viewer/viewer.h"

namespace deform::view {

class ScriptRunner {
 public:
  enum class State { Running, Done, Failed };

  /// `connect` commands take their address from the script and everything else (token, TLS,
  /// timeout) from `base`.
  ScriptRunner(std::vector<ScriptCommand> commands, Viewer& viewer, client::ConnectOptions base);

  /// What `screenshot-window PATH` calls: writes the window as shown (none: the command fails,
  /// as it does headless).
  void set_window_capture(std::function<Status(const std::string&)> capture) {
    capture_ = std::move(capture);
  }

  /// Runs what can run now; call once per frame after Viewer::update().
  State step();
  State state() const { return state_; }
  /// What failed, naming the script line.
  const std::string& error() const { return error_; }

 private:
  Status run(const ScriptCommand& c);

  std::vector<ScriptCommand> commands_;
  Viewer& viewer_;
  client::ConnectOptions base_;
  std::size_t next_ = 0;
  State state_ = State::Running;
  std::string error_;
  // The command being waited on: a deadline, or a frame count with a deadline.
  bool waiting_ = false;
  client::Clock::time_point wait_until_;
  std::uint64_t wait_frames_ = 0;
  std::function<Status(const std::string&)> capture_;
};

}  // namespace deform::view
