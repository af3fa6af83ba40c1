// Format names, dispatch to the per-format readers and writers, and file access.
#include "io/mesh_io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <string>

#include "common/index.h"
#include "io/io_detail.h"
#include "mesh/primitives.h"

namespace deform {
namespace {

std::string errno_text(int e) {
  return std::strerror(e);
}

/// The bytes of a file, in an anonymous mapping (not zero-filled by us, and backed by huge
/// pages where the kernel allows: page faults dominate reading a 100 MB file otherwise). The
/// file itself is read(), not mapped, so that a file truncated while we parse it cannot
/// raise SIGBUS.
class FileBytes {
 public:
  FileBytes() = default;
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  FileBytes(FileBytes&& o) noexcept : data_(o.data_), size_(o.size_), capacity_(o.capacity_) {
    o.data_ = nullptr;
    o.size_ = o.capacity_ = 0;
  }
  FileBytes& operator=(FileBytes&&) = delete;
  ~FileBytes() {
    if (data_) ::munmap(data_, capacity_);
  }
  /// Maps `n` bytes; false when the memory is not available.
  bool allocate(std::size_t n) {
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    capacity_ = (n + kHuge) & ~(kHuge - 1);
    void* p =
        ::mmap(nullptr, capacity_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) {
      capacity_ = 0;
      return false;
    }
#ifdef MADV_HUGEPAGE
    ::madvise(p, capacity_, MADV_HUGEPAGE);  // a hint; failure is harmless
#endif
    data_ = static_cast<char*>(p);
    return true;
  }
  char* data() {
    return data_;
  }
  std::size_t& size() {
    return size_;
  }
  std::string_view view() const {
    return {data_, size_};
  }

 private:
  char* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
};

/// Reads a whole regular file. NotFound when it cannot be opened.
Result<FileBytes> slurp(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return not_found("cannot open '" + path + "': " + errno_text(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return invalid_argument("'" + path + "' is not a regular file");
  }
  FileBytes out;
  const std::size_t expected = to_size(st.st_size);
  if (!out.allocate(expected)) {
    ::close(fd);
    return resource_exhausted("'" + path + "' (" + std::to_string(st.st_size) +
                              " bytes) does not fit in memory");
  }
  while (out.size() < expected) {
    const ssize_t n = ::read(fd, out.data() + out.size(), expected - out.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      return data_loss("reading '" + path + "' failed at byte offset " +
                       std::to_string(out.size()) + ": " + errno_text(e));
    }
    if (n == 0) break;  // the file shrank while we read it
    out.size() += static_cast<std::size_t>(n);
  }
  ::close(fd);
  return out;
}

Result<std::string> write_impl(const Mesh& mesh, MeshFormat format, const WriteOptions& options) {
  DEFORM_RETURN_IF_ERROR(detail::check_precision(format, options));
  const Eigen::MatrixX3d& V = positions(mesh);
  const TetMesh* tm = std::get_if<TetMesh>(&mesh);
  DEFORM_RETURN_IF_ERROR(detail::check_writable(V, tm ? tm->F : std::get<TriangleMesh>(mesh).F,
                                                tm ? &tm->T : nullptr));
  // The surface written for a tet mesh by the surface-only formats: F, or T's boundary.
  Eigen::MatrixX3i boundary;
  const Eigen::MatrixX3i* F = tm ? &tm->F : &std::get<TriangleMesh>(mesh).F;
  if (tm && tm->F.rows() == 0 && format != MeshFormat::Medit) {
    boundary = boundary_faces(tm->T);
    F = &boundary;
  }
  switch (format) {
    case MeshFormat::Obj: return detail::write_obj(V, *F, options);
    case MeshFormat::Off: return detail::write_off(V, *F, options);
    case MeshFormat::Ply: return detail::write_ply(V, *F, options);
    case MeshFormat::Medit:
      return detail::write_medit(V, *F, tm ? tm->T : Eigen::MatrixX4i(), options);
    case MeshFormat::Stl: return detail::write_stl(V, *F);
    case MeshFormat::Draco: return detail::write_draco(V, *F, options);
  }
  return invalid_argument("unknown mesh format");
}

Status write_file_impl(const Mesh& mesh, const std::string& path, const WriteOptions& options) {
  DEFORM_ASSIGN_OR_RETURN(const MeshFormat format, mesh_format_from_path(path));
  DEFORM_ASSIGN_OR_RETURN(const std::string bytes, write_mesh(mesh, format, options));
  return detail::write_file_atomically(bytes, path);
}

}  // namespace

namespace detail {

Status check_writable(const Eigen::MatrixX3d& V, const FaceView& F, const Eigen::MatrixX4i* T) {
  const Eigen::Index nv = V.rows();
  for (Eigen::Index i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(V(i, k)))
        return invalid_argument("vertex " + std::to_string(i) + " has a non-finite coordinate");
  for (Eigen::Index i = 0; i < F.size(); ++i)
    for (int k = 0, n = F.corner_count(i); k < n; ++k)
      if (F.id(i, k) < 0 || F.id(i, k) >= nv)
        return invalid_argument("face " + std::to_string(i) + " references vertex " +
                                std::to_string(F.id(i, k)) + " but the mesh has " +
                                std::to_string(nv) + " vertices");
  if (T) {
    for (Eigen::Index i = 0; i < T->rows(); ++i)
      for (int k = 0; k < 4; ++k)
        if ((*T)(i, k) < 0 || (*T)(i, k) >= nv)
          return invalid_argument("tetrahedron " + std::to_string(i) + " references vertex " +
                                  std::to_string((*T)(i, k)) + " but the mesh has " +
                                  std::to_string(nv) + " vertices");
  }
  return {};
}

Status check_precision(MeshFormat format, const WriteOptions& options) {
  if ((format == MeshFormat::Obj || format == MeshFormat::Off || format == MeshFormat::Ply ||
       format == MeshFormat::Medit) &&
      (options.precision < 1 || options.precision > 17))
    return invalid_argument("WriteOptions::precision is " + std::to_string(options.precision) +
                            ", expected 1 to 17");
  return {};
}

Status write_file_atomically(const std::string& bytes, const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "."
                          : slash == 0               ? "/"
                                                     : path.substr(0, slash);
  static std::atomic<unsigned> counter{0};
  const std::string tmp =
      path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1)) +
      "." + std::to_string(std::chrono::steady_clock::now().time_since_epoch().count());
  // Messages name the caller's path (the temporary name is an implementation detail).
  auto fail = [&](const std::string& what, int e) -> Status {
    const std::string msg = what + " '" + path + "': " + errno_text(e);
    if (e == ENOENT || e == ENOTDIR) return not_found(msg);
    if (e == ENOSPC || e == EDQUOT || e == EFBIG) return resource_exhausted(msg);
    if (e == EACCES || e == EPERM || e == EROFS) return failed_precondition(msg);
    return internal_error(msg);
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) return fail("cannot write", errno);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      return fail("cannot write", e);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    return fail("cannot fsync", e);
  }
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    return fail("cannot close", e);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    return fail("cannot write", e);
  }
  // Make the rename itself durable.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return {};
}

Result<std::string> file_contents(const std::string& path) {
  DEFORM_ASSIGN_OR_RETURN(const FileBytes bytes, slurp(path));
  return std::string(bytes.view());
}

Result<Mesh> read_any(std::string_view bytes, MeshFormat format, const ReadLimits& limits,
                      PolygonList* polygons, SourceLayout* layout) {
  try {
    if (bytes.empty())
      return invalid_argument(std::string("empty ") + mesh_format_name(format) + " file");
    switch (format) {
      case MeshFormat::Obj: return read_obj(bytes, limits, polygons, layout);
      case MeshFormat::Off: return read_off(bytes, limits, polygons, layout);
      case MeshFormat::Ply: return read_ply(bytes, limits, polygons, layout);
      case MeshFormat::Stl: return read_stl(bytes, limits);
      case MeshFormat::Medit: return read_medit(bytes, limits);
      case MeshFormat::Draco: return read_draco(bytes, limits);
    }
    return invalid_argument("unknown mesh format");
  } catch (const std::bad_alloc&) {
    return resource_exhausted(std::string("out of memory reading a ") + mesh_format_name(format) +
                              " file of " + std::to_string(bytes.size()) + " bytes");
  } catch (const std::exception& e) {
    return internal_error(std::string("reading a ") + mesh_format_name(format) +
                          " file: " + e.what());
  } catch (...) {
    return internal_error(std::string("reading a ") + mesh_format_name(format) +
                          " file: unknown exception");
  }
}

}  // namespace detail

Result<MeshFormat> mesh_format_from_name(std::string_view name) {
  if (!name.empty() && name[0] == '.') name.remove_prefix(1);
  struct Entry {
    const char* name;
    MeshFormat format;
  };
  static const Entry kNames[] = {{"obj", MeshFormat::Obj},    {"off", MeshFormat::Off},
                                 {"ply", MeshFormat::Ply},    {"stl", MeshFormat::Stl},
                                 {"mesh", MeshFormat::Medit}, {"drc", MeshFormat::Draco}};
  for (const Entry& e : kNames) {
    if (name.size() != std::strlen(e.name)) continue;
    bool same = true;
    for (std::size_t i = 0; i < name.size() && same; ++i) {
      char c = name[i];
      if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
      same = c == e.name[i];
    }
    if (same) return e.format;
  }
  std::string shown(name.substr(0, 40));
  return invalid_argument("unknown mesh format '" + shown +
                          "'; known formats: obj, off, ply, stl, mesh, drc");
}

Result<MeshFormat> mesh_format_from_path(std::string_view path) {
  const std::size_t slash = path.find_last_of('/');
  const std::string_view file = slash == std::string_view::npos ? path : path.substr(slash + 1);
  const std::size_t dot = file.find_last_of('.');
  if (dot == std::string_view::npos || dot + 1 == file.size()) {
    std::string m(1, '\'');
    m.append(path.substr(0, 200));
    m.append("' has no file extension; known formats: obj, off, ply, stl, mesh, drc");
    return invalid_argument(std::move(m));
  }
  auto r = mesh_format_from_name(file.substr(dot + 1));
  if (!r.is_ok()) return r.status().with_context(std::string(path.substr(0, 200)));
  return r;
}

const char* mesh_format_name(MeshFormat f) {
  switch (f) {
    case MeshFormat::Obj: return "obj";
    case MeshFormat::Off: return "off";
    case MeshFormat::Ply: return "ply";
    case MeshFormat::Stl: return "stl";
    case MeshFormat::Medit: return "mesh";
    case MeshFormat::Draco: return "drc";
  }
  return "unknown";
}

Result<Mesh> read_mesh(std::string_view bytes, MeshFormat format, const ReadLimits& limits) {
  return detail::read_any(bytes, format, limits, nullptr, nullptr);
}

Result<Mesh> read_mesh_file(const std::string& path, const ReadLimits& limits) {
  try {
    DEFORM_ASSIGN_OR_RETURN(const MeshFormat format, mesh_format_from_path(path));
    DEFORM_ASSIGN_OR_RETURN(const FileBytes bytes, slurp(path));
    Result<Mesh> r = read_mesh(bytes.view(), format, limits);
    if (!r.is_ok()) return r.status().with_context(path);
    return r;
  } catch (const std::bad_alloc&) {
    return resource_exhausted("out of memory reading '" + path + "'");
  } catch (const std::exception& e) {
    return internal_error("reading '" + path + "': " + e.what());
  }
}

Result<std::string> write_mesh(const Mesh& mesh, MeshFormat format, const WriteOptions& options) {
  return detail::guarded_write(format, [&] { return write_impl(mesh, format, options); });
}

Status write_mesh_file(const Mesh& mesh, const std::string& path, const WriteOptions& options) {
  try {
    return write_file_impl(mesh, path, options);
  } catch (const std::bad_alloc&) {
    return resource_exhausted("out of memory writing '" + path + "'");
  } catch (const std::exception& e) {
    return internal_error("writing '" + path + "': " + e.what());
  }
}

}  // namespace deform
