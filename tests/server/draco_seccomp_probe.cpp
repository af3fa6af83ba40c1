// deformd-decode-seccomp-probe (tests only): the Draco decoder program, which once sandboxed
// makes the system call that a decoder taken over by its input would: DEFORM_PROBE_SYSCALL is
// "socket" (the default), "open", or "none" (decode as deformd-decode does).
#include <fcntl.h>
#include <sys/socket.h>

#include <cstdlib>
#include <cstring>

#include "server/draco_sandbox.h"

namespace {

void forbidden_call() {
  const char* what = std::getenv("DEFORM_PROBE_SYSCALL");
  if (what && std::strcmp(what, "none") == 0) return;
  if (what && std::strcmp(what, "open") == 0) {
    ::open("/etc/hostname", O_RDONLY | O_CLOEXEC);
  } else {
    ::socket(AF_INET, SOCK_STREAM, 0);
  }
}

}  // namespace

int main() {
  return deform::server::decoder_main(forbidden_call);
}
