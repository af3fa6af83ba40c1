#include "server/snapshot.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace deform::server {
namespace {

constexpr char kMagic[8] = {'D', 'E', 'F', 'O', 'R', 'M', 'S', 'S'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeader = 8 + 4 + 4 + 8 + 8;  // magic, version, reserved, length, checksum

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

template <class T>
void put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <class T>
T get(const std::string& in, std::size_t offset) {
  T v;
  std::memcpy(&v, in.data() + offset, sizeof v);
  return v;
}

Status os_error(const std::string& what, const std::string& path) {
  return internal_error(what + " '" + path + "': " + std::strerror(errno));
}

// "session 'ID' mesh snapshot" for "ID.mesh": what a client may read about a bad file.
std::string describe(const std::string& name) {
  const auto dot = name.rfind('.');
  const std::string id = name.substr(0, dot),
                    kind = dot == std::string::npos ? "" : name.substr(dot + 1);
  return "session '" + id + "' " + kind + " snapshot";
}

}  // namespace

bool valid_session_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') return false;
  return true;
}

std::string frame_blob(const std::string& payload) {
  std::string data;
  data.reserve(kHeader + payload.size());
  data.append(kMagic, sizeof kMagic);
  put<std::uint32_t>(data, kVersion);
  put<std::uint32_t>(data, 0);
  put<std::uint64_t>(data, payload.size());
  put<std::uint64_t>(data, fnv1a(payload));
  data += payload;
  return data;
}

Status unframe_blob(const std::string& data, const std::string& what, std::string* payload) {
  if (data.size() < kHeader || std::memcmp(data.data(), kMagic, sizeof kMagic) != 0) {
    return data_loss(what + ": not a deformd snapshot (bad magic or shorter than its header)");
  }
  const auto version = get<std::uint32_t>(data, 8);
  if (version != kVersion)
    return data_loss(what + ": snapshot format " + std::to_string(version) + " is not supported");
  const auto length = get<std::uint64_t>(data, 16);
  const auto checksum = get<std::uint64_t>(data, 24);
  if (length != data.size() - kHeader) {
    return data_loss(what + ": truncated (header says " + std::to_string(length) +
                     " payload bytes, it has " + std::to_string(data.size() - kHeader) + ")");
  }
  *payload = data.substr(kHeader);
  if (fnv1a(*payload) != checksum)
    return data_loss(what + ": checksum mismatch (the snapshot is corrupt)");
  return Status::ok();
}

LoadedSession decode_session(const std::string& id, const std::string& mesh,
                             const std::string* state,
                             const std::function<std::string(const char* kind)>& where) {
  LoadedSession l;
  l.session_id = id;
  std::string payload;
  l.file = where("mesh");
  l.status = unframe_blob(mesh, describe(id + ".mesh"), &payload);
  if (l.status.is_ok() && !l.mesh.ParseFromString(payload)) {
    l.status = data_loss(describe(id + ".mesh") + ": the payload does not parse");
  }
  if (l.status.is_ok() && l.mesh.session_id() != id) {
    // The id inside is untrusted data too: only a valid id is echoed.
    l.status =
        data_loss(describe(id + ".mesh") + ": holds " +
                  (valid_session_id(l.mesh.session_id()) ? "session '" + l.mesh.session_id() + "'"
                                                         : "another session"));
  }
  if (l.status.is_ok() && state) {
    l.file = where("state");
    l.status = unframe_blob(*state, describe(id + ".state"), &payload);
    if (l.status.is_ok() && !l.state.ParseFromString(payload)) {
      l.status = data_loss(describe(id + ".state") + ": the payload does not parse");
    }
    l.has_state = l.status.is_ok();
  }
  if (l.status.is_ok()) l.file.clear();
  return l;
}

Result<std::unique_ptr<SnapshotStore>> SnapshotStore::open(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return failed_precondition("cannot create --data-dir '" + dir + "': " + ec.message());
  if (access(dir.c_str(), W_OK | X_OK) != 0) {
    return failed_precondition("--data-dir '" + dir + "' is not writable: " + std::strerror(errno));
  }
  return std::unique_ptr<SnapshotStore>(new SnapshotStore(std::filesystem::absolute(dir).string()));
}

Status SnapshotStore::write_file(const std::string& name, const std::string& payload) {
  const std::string data = frame_blob(payload);

  const std::string path = dir_ + "/" + name;
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return os_error("cannot create", tmp);
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const Status s = os_error("cannot write", tmp);
      ::close(fd);
      ::unlink(tmp.c_str());
      return s;
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const Status s = os_error("cannot fsync", tmp);
    ::close(fd);
    ::unlink(tmp.c_str());
    return s;
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const Status s = os_error("cannot rename", tmp);
    ::unlink(tmp.c_str());
    return s;
  }
  // The rename is atomic; syncing the folder makes it durable.
  const int dfd = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Status::ok();
}

Status SnapshotStore::read_file(const std::string& name, const std::string& what,
                                std::string* data) const {
  // Messages name the session and which of its files, never the path: they reach clients (a
  // broken session answers DATA_LOSS); Loaded::file has the path for the server's log.
  std::ifstream in(dir_ + "/" + name, std::ios::binary);
  if (!in) return data_loss(what + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  *data = ss.str();
  return Status::ok();
}

std::recursive_mutex& SnapshotStore::stripe(const std::string& session_id) {
  return stripes_[std::hash<std::string>{}(session_id) % stripes_.size()];
}

std::unique_lock<std::recursive_mutex> SnapshotStore::lock(const std::string& session_id) {
  return std::unique_lock<std::recursive_mutex>(stripe(session_id));
}

Status SnapshotStore::write_mesh(const snap::SessionMesh& mesh) {
  if (!valid_session_id(mesh.session_id())) return internal_error("bad session id for a snapshot");
  const auto held = lock(mesh.session_id());
  return write_file(mesh.session_id() + ".mesh", mesh.SerializeAsString());
}

Status SnapshotStore::write_state(const std::string& session_id, const snap::SessionState& state) {
  if (!valid_session_id(session_id)) return internal_error("bad session id for a snapshot");
  const auto held = lock(session_id);
  return write_file(session_id + ".state", state.SerializeAsString());
}

void SnapshotStore::remove(const std::string& session_id) {
  if (!valid_session_id(session_id)) return;
  const auto held = lock(session_id);
  ::unlink((dir_ + "/" + session_id + ".mesh").c_str());
  ::unlink((dir_ + "/" + session_id + ".state").c_str());
}

std::vector<SnapshotStore::Loaded> SnapshotStore::load_all() const {
  std::vector<Loaded> out;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir_, ec)) {
    if (entry.path().extension() != ".mesh") continue;
    const std::string id = entry.path().stem().string();
    if (!valid_session_id(id)) continue;
    const auto where = [this, &id](const char* kind) { return dir_ + "/" + id + "." + kind; };
    std::string mesh, state;
    Status read = read_file(id + ".mesh", describe(id + ".mesh"), &mesh);
    const bool has_state = std::filesystem::exists(where("state"));
    if (read.is_ok() && has_state) read = read_file(id + ".state", describe(id + ".state"), &state);
    if (!read.is_ok()) {
      Loaded l;
      l.session_id = id;
      l.status = read;
      l.file = where(mesh.empty() ? "mesh" : "state");
      out.push_back(std::move(l));
      continue;
    }
    out.push_back(decode_session(id, mesh, has_state ? &state : nullptr, where));
  }
  std::sort(out.begin(), out.end(),
            [](const Loaded& a, const Loaded& b) { return a.session_id < b.session_id; });
  return out;
}

}  // namespace deform::server
