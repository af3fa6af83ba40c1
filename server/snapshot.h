// Durable session snapshots in --data-dir. Each file is written atomically (temporary file in
// the same folder, fsync, rename, fsync of the folder), framed with a magic, a format version,
// the payload length and a 64-bit checksum, so a torn or corrupted file is detected on load.
#pragma once

#include <array>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/status.h"
#include "deform/snapshot/v1/snapshot.pb.h"

namespace deform::server {

namespace snap = ::deform::snapshot::v1;

class SnapshotStore {
 public:
  /// Uses (and creates) `dir`. Errors: FailedPrecondition when it cannot be created or written.
  static Result<std::unique_ptr<SnapshotStore>> open(const std::string& dir);

  /// Writes <id>.mesh. Errors: Internal with the OS error (the previous file stays intact).
  Status write_mesh(const snap::SessionMesh& mesh);
  /// Writes <id>.state.
  Status write_state(const std::string& session_id, const snap::SessionState& state);
  /// Removes a session's files (closing a session).
  void remove(const std::string& session_id);

  /// Serializes one session's writes: hold it across capturing a session's state and writing
  /// it, so two writers (a CreateSession and the periodic snapshot) neither share a temporary
  /// file nor put an older state over a newer one. Writes of other sessions go on in parallel
  /// (striped by id). The write_* calls take it too (it is recursive).
  std::unique_lock<std::recursive_mutex> lock(const std::string& session_id);

  struct Loaded {
    std::string session_id;
    /// DataLoss naming the session, which of its files (mesh or state) and what is wrong, or
    /// ok. Never the file's path: the message reaches clients.
    Status status;
    std::string file;  ///< the path of the file that failed, for the server's log ("" when ok)
    snap::SessionMesh mesh;
    bool has_state = false;
    snap::SessionState state;
  };
  /// Every session found in the folder, sorted by id.
  std::vector<Loaded> load_all() const;

  const std::string& dir() const { return dir_; }

 private:
  explicit SnapshotStore(std::string dir) : dir_(std::move(dir)) {}
  Status write_file(const std::string& name, const std::string& payload);
  std::recursive_mutex& stripe(const std::string& session_id);
  Status read_file(const std::string& name, std::string* payload) const;

  std::string dir_;
  std::array<std::recursive_mutex, 32> stripes_;
};

}  // namespace deform::server
