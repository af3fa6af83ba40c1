// The sandboxed Draco decoder's seccomp filter: a forbidden system call kills the child with
// SIGSYS and the upload is refused as INVALID_ARGUMENT; real decodes still work under it.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>

#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "server/draco_sandbox.h"
#include "support/process.h"

namespace deform {
namespace {

std::string draco_bytes() {
  auto bytes = write_mesh(Mesh(icosphere(3)), MeshFormat::Draco);
  EXPECT_TRUE(bytes.is_ok());
  return bytes.is_ok() ? *bytes : std::string();
}

// Runs `program` with `input` on stdin (and /dev/null as stdout); the raw wait status.
int run_with_input(const std::string& program, const std::string& input) {
  int in[2];
  if (pipe(in) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(in[0], 0);
    close(in[0]);
    close(in[1]);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1);
    char* argv[] = {const_cast<char*>(program.c_str()), nullptr};
    execv(program.c_str(), argv);
    _exit(127);
  }
  close(in[0]);
  signal(SIGPIPE, SIG_IGN);
  [[maybe_unused]] const ssize_t w = write(in[1], input.data(), input.size());
  close(in[1]);
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

class DecoderEnv {
 public:
  DecoderEnv(const std::string& program, const char* probe) {
    setenv("DEFORMD_DECODE", program.c_str(), 1);
    if (probe) setenv("DEFORM_PROBE_SYSCALL", probe, 1);
  }
  ~DecoderEnv() {
    unsetenv("DEFORMD_DECODE");
    unsetenv("DEFORM_PROBE_SYSCALL");
  }
};

const std::string kProbe = testing::binary_path("deformd-decode-seccomp-probe");

TEST(DracoSeccomp, AForbiddenSystemCallKillsTheDecoderWithSigsys) {
#ifdef DEFORM_SANITIZED
  GTEST_SKIP() << "a sanitized decoder runs without its seccomp filter (draco_sandbox.cpp)";
#endif
  for (const char* call : {"socket", "open"}) {
    setenv("DEFORM_PROBE_SYSCALL", call, 1);
    const int status = run_with_input(kProbe, draco_bytes());
    unsetenv("DEFORM_PROBE_SYSCALL");
    ASSERT_TRUE(WIFSIGNALED(status)) << call << ": exit status " << WEXITSTATUS(status);
    EXPECT_EQ(WTERMSIG(status), SIGSYS) << call << ": " << strsignal(WTERMSIG(status));
  }
}

TEST(DracoSeccomp, TheParentRefusesTheUploadAsInvalidArgument) {
#ifdef DEFORM_SANITIZED
  GTEST_SKIP() << "a sanitized decoder runs without its seccomp filter (draco_sandbox.cpp)";
#endif
  DecoderEnv env(kProbe, "socket");
  const auto r = server::decode_draco_sandboxed(draco_bytes(), ReadLimits{});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), ErrorCode::InvalidArgument) << r.status().to_string();
  EXPECT_NE(r.status().message().find("forbidden system call"), std::string::npos)
      << r.status().message();
}

TEST(DracoSeccomp, RealDecodesWorkUnderTheFilter) {
  const std::string bytes = draco_bytes();
  {
    DecoderEnv env(kProbe, "none");  // the same decoder_main, filter installed, nothing forbidden
    const auto r = server::decode_draco_sandboxed(bytes, ReadLimits{});
    ASSERT_TRUE(r.is_ok()) << r.status().to_string();
    EXPECT_EQ(vertex_count(*r), icosphere(3).vertex_count());
  }
  const auto real = server::decode_draco_sandboxed(bytes, ReadLimits{});  // deformd-decode itself
  ASSERT_TRUE(real.is_ok()) << real.status().to_string();
  // Garbage still answers the decoder's own error, not a filter kill.
  const auto bad = server::decode_draco_sandboxed("DRACO" + std::string(200, '\x7f'), ReadLimits{});
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().code(), ErrorCode::InvalidArgument);
  EXPECT_EQ(bad.status().message().find("forbidden system call"), std::string::npos)
      << bad.status().message();
  // And a decoder out of memory is still ResourceExhausted.
#ifndef DEFORM_SANITIZED
  server::SandboxLimits tight;
  tight.address_space_bytes = 16u << 20;
  const auto big = write_mesh(Mesh(icosphere(7)), MeshFormat::Draco);
  ASSERT_TRUE(big.is_ok());
  const auto oom = server::decode_draco_sandboxed(*big, ReadLimits{}, tight);
  ASSERT_FALSE(oom.is_ok());
  EXPECT_EQ(oom.status().code(), ErrorCode::ResourceExhausted) << oom.status().to_string();
#endif
}

}  // namespace
}  // namespace deform
