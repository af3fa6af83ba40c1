#include "server/draco_sandbox.h"

#include <fcntl.h>
#include <poll.h>
#include <seccomp.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

namespace deform::server {
namespace {

// The protocol on the decoder's stdout (draco_sandbox.h).
constexpr char kOk[8] = {'D', 'R', 'C', 'O', 'K', 0, 0, 0};
constexpr char kErr[8] = {'D', 'R', 'C', 'E', 'R', 'R', 0, 0};

bool write_all(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace

bool install_decoder_seccomp(std::string* error) {
  if (::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) {
    *error = std::string("prctl(PR_SET_NO_NEW_PRIVS) failed: ") + std::strerror(errno);
    return false;
  }
  scmp_filter_ctx ctx = seccomp_init(SCMP_ACT_KILL_PROCESS);
  if (!ctx) {
    *error = "seccomp_init failed";
    return false;
  }
  const auto allow = [ctx](int syscall, unsigned n = 0, scmp_arg_cmp a = {}, scmp_arg_cmp b = {}) {
    const int r = n == 0   ? seccomp_rule_add(ctx, SCMP_ACT_ALLOW, syscall, 0)
                  : n == 1 ? seccomp_rule_add(ctx, SCMP_ACT_ALLOW, syscall, 1, a)
                           : seccomp_rule_add(ctx, SCMP_ACT_ALLOW, syscall, 2, a, b);
    return r == 0;
  };
  const scmp_arg_cmp no_exec = SCMP_A2(SCMP_CMP_MASKED_EQ, PROT_EXEC, 0);
  // The pipes: the input on stdin, the answer on stdout (stderr for a last word).
  bool ok = allow(SCMP_SYS(read), 1, SCMP_A0(SCMP_CMP_EQ, 0)) &&
            allow(SCMP_SYS(write), 1, SCMP_A0(SCMP_CMP_EQ, 1)) &&
            allow(SCMP_SYS(write), 1, SCMP_A0(SCMP_CMP_EQ, 2)) && allow(SCMP_SYS(close));
  // Memory: malloc and the C++ runtime (never executable mappings).
  ok = ok && allow(SCMP_SYS(brk)) && allow(SCMP_SYS(mmap), 1, no_exec) &&
       allow(SCMP_SYS(mprotect), 1, no_exec) && allow(SCMP_SYS(munmap)) &&
       allow(SCMP_SYS(mremap)) && allow(SCMP_SYS(madvise));
  // Threads' locks, time, randomness for the allocator, and the ways out. abort() (an
  // exception nobody caught) blocks signals and sends SIGABRT to this process only.
  ok = ok && allow(SCMP_SYS(futex)) && allow(SCMP_SYS(clock_gettime)) &&
       allow(SCMP_SYS(getrandom)) && allow(SCMP_SYS(exit)) && allow(SCMP_SYS(exit_group)) &&
       allow(SCMP_SYS(rt_sigreturn)) && allow(SCMP_SYS(rt_sigprocmask)) &&
       allow(SCMP_SYS(rt_sigaction)) && allow(SCMP_SYS(getpid)) && allow(SCMP_SYS(gettid)) &&
       allow(SCMP_SYS(tgkill), 1, SCMP_A0(SCMP_CMP_EQ, static_cast<scmp_datum_t>(::getpid())));
  if (!ok) {
    *error = "seccomp_rule_add failed";
    seccomp_release(ctx);
    return false;
  }
  const int r = seccomp_load(ctx);
  seccomp_release(ctx);
  if (r != 0) {
    *error = std::string("seccomp_load failed: ") + std::strerror(-r);
    return false;
  }
  return true;
}

std::string decoder_path() {
  if (const char* env = std::getenv("DEFORMD_DECODE"); env && *env) return env;
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "deformd-decode";
  return (self.parent_path() / "deformd-decode").string();
}

std::string decoder_reply(std::string_view input) {
  Result<Mesh> mesh = read_mesh(input, MeshFormat::Draco);
  std::string out;
  if (!mesh.is_ok()) {
    const auto code = static_cast<std::uint32_t>(mesh.status().code());
    const std::string& m = mesh.status().message();
    out.append(kErr, 8);
    out.append(reinterpret_cast<const char*>(&code), 4);
    out.append(m);
    return out;
  }
  const TriangleMesh* t = std::get_if<TriangleMesh>(&*mesh);
  if (!t) return out;
  const std::uint64_t nv = static_cast<std::uint64_t>(t->V.rows()),
                      nf = static_cast<std::uint64_t>(t->F.rows());
  out.reserve(24 + nv * 24 + nf * 12);
  out.append(kOk, 8);
  out.append(reinterpret_cast<const char*>(&nv), 8);
  out.append(reinterpret_cast<const char*>(&nf), 8);
  for (std::uint64_t i = 0; i < nv; ++i) {
    for (int c = 0; c < 3; ++c) {
      const double x = t->V(static_cast<Eigen::Index>(i), c);
      out.append(reinterpret_cast<const char*>(&x), 8);
    }
  }
  for (std::uint64_t i = 0; i < nf; ++i) {
    for (int c = 0; c < 3; ++c) {
      const std::int32_t v = t->F(static_cast<Eigen::Index>(i), c);
      out.append(reinterpret_cast<const char*>(&v), 4);
    }
  }
  return out;
}

int decoder_main(void (*after_sandbox)()) {
#ifndef DEFORM_SANITIZED
  // Before the first byte of the untrusted input is read.
  std::string error;
  if (!install_decoder_seccomp(&error)) {
    const std::string m = "deformd-decode: " + error + "\n";
    write_all(2, m.data(), m.size());
    return 3;
  }
#else
  // The sanitizers' runtimes need system calls of their own (LSan's exit-time leak check
  // ptraces the process): a sanitized decoder runs under its rlimits only.
#endif
  if (after_sandbox) after_sandbox();
  std::string input;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(0, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    input.append(buf, static_cast<std::size_t>(n));
  }
  const std::string reply = decoder_reply(input);
  if (reply.empty()) return 2;
  return write_all(1, reply.data(), reply.size()) ? 0 : 1;
}

Result<Mesh> decode_draco_sandboxed(std::string_view bytes, const ReadLimits& read_limits,
                                    const SandboxLimits& limits) {
  const std::string program = decoder_path();
  if (::access(program.c_str(), X_OK) != 0) {
    return internal_error("the Draco decoder program '" + program + "' is missing");
  }
  int in_pipe[2], out_pipe[2];
  if (::pipe2(in_pipe, O_CLOEXEC) != 0) return internal_error("pipe failed");
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) {
    ::close(in_pipe[0]);
    ::close(in_pipe[1]);
    return internal_error("pipe failed");
  }
  const pid_t pid = ::fork();
  if (pid < 0) return internal_error(std::string("fork failed: ") + std::strerror(errno));
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    ::dup2(in_pipe[0], 0);
    ::dup2(out_pipe[1], 1);
#ifndef DEFORM_SANITIZED
    const rlimit as{limits.address_space_bytes, limits.address_space_bytes};
    ::setrlimit(RLIMIT_AS, &as);
#else
    // A sanitized decoder maps terabytes of shadow memory and cannot start under RLIMIT_AS;
    // its allocator's own caps (sanitizer_child_env below) stand in for it.
#endif
    const rlimit cpu{static_cast<rlim_t>(limits.cpu_seconds),
                     static_cast<rlim_t>(limits.cpu_seconds + 1)};
    ::setrlimit(RLIMIT_CPU, &cpu);
    const rlimit core{0, 0};
    ::setrlimit(RLIMIT_CORE, &core);
    char* argv[] = {const_cast<char*>(program.c_str()), nullptr};
    ::execv(program.c_str(), argv);
    ::_exit(127);
  }
  ::close(in_pipe[0]);
  ::close(out_pipe[1]);
  const int to_child = in_pipe[1], from_child = out_pipe[0];
  ::fcntl(to_child, F_SETFL, O_NONBLOCK);
  ::fcntl(from_child, F_SETFL, O_NONBLOCK);

  std::string output;
  std::size_t written = 0;
  bool timed_out = false;
  const auto deadline = std::chrono::steady_clock::now() + limits.wall;
  // The output can be large: cap it by what the read limits allow (plus the header).
  const std::size_t max_output = 64 + read_limits.max_vertices * 24 + read_limits.max_faces * 12;
  int child_out = from_child, child_in = to_child;
  while (child_out >= 0) {
    if (written == bytes.size() && child_in >= 0) {
      ::close(child_in);
      child_in = -1;
    }
    pollfd fds[2];
    int n = 0;
    fds[n++] = {child_out, POLLIN, 0};
    if (child_in >= 0) fds[n++] = {child_in, POLLOUT, 0};
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    if (::poll(fds, static_cast<nfds_t>(n), static_cast<int>(std::min<long>(left.count(), 1000))) <
            0 &&
        errno != EINTR) {
      break;
    }
    if (n > 1 && (fds[1].revents & (POLLOUT | POLLERR | POLLHUP))) {
      const ssize_t w = ::write(child_in, bytes.data() + written,
                                std::min<std::size_t>(bytes.size() - written, 1 << 16));
      if (w > 0) {
        written += static_cast<std::size_t>(w);
      } else if (w < 0 && errno != EAGAIN && errno != EINTR) {
        ::close(child_in);  // the child stopped reading (it died)
        child_in = -1;
        written = bytes.size();
      }
    }
    if (fds[0].revents & (POLLIN | POLLHUP | POLLERR)) {
      char buf[1 << 16];
      const ssize_t r = ::read(child_out, buf, sizeof buf);
      if (r > 0) {
        output.append(buf, static_cast<std::size_t>(r));
        if (output.size() > max_output) {
          timed_out = false;
          break;
        }
      } else if (r == 0 || (errno != EAGAIN && errno != EINTR)) {
        ::close(child_out);
        child_out = -1;
      }
    }
  }
  if (child_in >= 0) ::close(child_in);
  if (child_out >= 0) ::close(child_out);
  int status = 0;
  if (::waitpid(pid, &status, WNOHANG) == 0) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
  }
  if (timed_out)
    return resource_exhausted("Draco decoding took longer than " +
                              std::to_string(limits.wall.count()) + " ms");
  if (output.size() > max_output)
    return resource_exhausted("the Draco mesh exceeds the vertex or face limit");
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    // Its seccomp filter killed it: decoding this input made a system call no decode needs
    // (an exploit's, most likely).
    if (sig == SIGSYS)
      return invalid_argument("the Draco decoder made a forbidden system call on this input");
    if (sig == SIGXCPU || sig == SIGKILL)
      return resource_exhausted("Draco decoding exceeded its CPU-time limit");
    // Aborts (bad_alloc under RLIMIT_AS) and crashes alike: the input made the decoder fail.
    return resource_exhausted(std::string("the Draco decoder ran out of its ") +
                              std::to_string(limits.address_space_bytes >> 20) +
                              " MiB memory limit or crashed (" + strsignal(sig) +
                              ") on this input");
  }
  return parse_decoder_reply(output, read_limits, status);
}

Result<Mesh> parse_decoder_reply(std::string_view output, const ReadLimits& read_limits,
                                 int status) {
  if (output.size() >= 12 && std::memcmp(output.data(), kErr, 8) == 0) {
    std::uint32_t code;
    std::memcpy(&code, output.data() + 8, 4);
    // The child is untrusted too: keep at most 1 KiB of its explanation, printable bytes only.
    std::string message(output.substr(12, 1024));
    for (char& ch : message)
      if (static_cast<unsigned char>(ch) < 0x20 || static_cast<unsigned char>(ch) > 0x7e) ch = '?';
    if (output.size() > 12 + 1024) message += " [...]";
    if (message.empty()) message = "the Draco decoder refused the data without saying why";
    if (code == static_cast<std::uint32_t>(ErrorCode::ResourceExhausted))
      return resource_exhausted(message);
    return invalid_argument(message);
  }
  if (output.size() < 24 || std::memcmp(output.data(), kOk, 8) != 0) {
    return internal_error("the Draco decoder answered nothing usable (exit status " +
                          std::to_string(status) + ")");
  }
  std::uint64_t nv, nf;
  std::memcpy(&nv, output.data() + 8, 8);
  std::memcpy(&nf, output.data() + 16, 8);
  if (nv > read_limits.max_vertices || nf > read_limits.max_faces ||
      output.size() != 24 + nv * 24 + nf * 12) {
    return internal_error("the Draco decoder's answer has the wrong size");
  }
  // What read_mesh promises (mesh_io.h), the decoder's answer must keep too.
  if (nv == 0 || nf == 0)
    return internal_error("the Draco decoder returned a mesh without vertices or faces");
  TriangleMesh m;
  m.V.resize(static_cast<Eigen::Index>(nv), 3);
  m.F.resize(static_cast<Eigen::Index>(nf), 3);
  const char* p = output.data() + 24;
  for (std::uint64_t i = 0; i < nv; ++i)
    for (int c = 0; c < 3; ++c, p += 8) std::memcpy(&m.V(static_cast<Eigen::Index>(i), c), p, 8);
  if (!m.V.allFinite()) return internal_error("the Draco decoder returned a non-finite position");
  for (std::uint64_t i = 0; i < nf; ++i) {
    for (int c = 0; c < 3; ++c, p += 4) {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      if (v < 0 || static_cast<std::uint64_t>(v) >= nv)
        return internal_error("the Draco decoder returned a bad face");
      m.F(static_cast<Eigen::Index>(i), c) = v;
    }
  }
  return Mesh(std::move(m));
}

}  // namespace deform::server
