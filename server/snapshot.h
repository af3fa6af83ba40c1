// Durable session snapshots in --data-dir. Each file is written atomically (temporary file in
// the same folder, fsync, rename, fsync of the folder), framed with a magic, a format version,
// the payload length and a 64-bit checksum, so a torn or corrupted file is detected on load.
// The framing and the decoding of a session's two blobs are shared with the Redis store
// (redis_store.h): a corrupt value there is DataLoss exactly like a corrupt file.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/status.h"
#include "deform/snapshot/v1/snapshot.pb.h"

namespace deform::server {

namespace snap = ::deform::snapshot::v1;

/// Session ids a store accepts: 1 to 64 of [A-Za-z0-9_-] (what SessionManager makes).
bool valid_session_id(const std::string& id);

/// `payload` framed for storage: magic, format version, reserved, length, 64-bit checksum.
std::string frame_blob(const std::string& payload);
/// The payload of a framed blob. Errors: DataLoss "<what>: ..." (bad magic or version,
/// truncated, checksum mismatch); `what` names the blob for a client ("session 'ID' mesh
/// snapshot"), never a path.
Status unframe_blob(const std::string& data, const std::string& what, std::string* payload);

/// One session as a store holds it.
struct LoadedSession {
  std::string session_id;
  /// DataLoss naming the session, which of its blobs (mesh or state) and what is wrong, or
  /// ok. Never the file's path: the message reaches clients.
  Status status;
  std::string file;  ///< where the blob that failed lives, for the server's log ("" when ok)
  snap::SessionMesh mesh;
  bool has_state = false;
  snap::SessionState state;
};

/// Decodes session `id`'s framed blobs (`state` null: it has none) into a LoadedSession; its
/// status says what is wrong with them. `where(kind)` names the blob of kind "mesh" or
/// "state" for the server's log.
LoadedSession decode_session(const std::string& id, const std::string& mesh,
                             const std::string* state,
                             const std::function<std::string(const char* kind)>& where);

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

  using Loaded = LoadedSession;
  /// Every session found in the folder, sorted by id.
  std::vector<Loaded> load_all() const;

  const std::string& dir() const { return dir_; }

 private:
  explicit SnapshotStore(std::string dir) : dir_(std::move(dir)) {}
  Status write_file(const std::string& name, const std::string& payload);
  std::recursive_mutex& stripe(const std::string& session_id);
  /// The file's bytes. Errors: DataLoss "<what>: cannot open".
  Status read_file(const std::string& name, const std::string& what, std::string* data) const;

  std::string dir_;
  std::array<std::recursive_mutex, 32> stripes_;
};

}  // namespace deform::server
