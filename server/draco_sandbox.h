// Decoding uploaded Draco outside the server process. Debian's Draco 1.5.5 decoder has known
// allocation and overflow bugs on malicious input (a 61-byte file can allocate gigabytes), so
// deformd never runs it in its own address space: a child process (`deformd-decode`, built
// next to deformd) decodes with an address-space and a CPU-time limit, under a seccomp filter
// (install_decoder_seccomp), and hands back raw arrays.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>

#include "common/status.h"
#include "io/mesh_io.h"
#include "mesh/mesh.h"

namespace deform::server {

struct SandboxLimits {
  std::size_t address_space_bytes = 2ull << 30;  ///< RLIMIT_AS of the decoder
  int cpu_seconds = 20;                          ///< RLIMIT_CPU of the decoder
  std::chrono::milliseconds wall{30'000};        ///< killed after this long
};

/// Decodes a Draco buffer in a sandboxed child process. Errors: InvalidArgument (the data does
/// not decode, with the decoder's message; or decoding it made a forbidden system call),
/// ResourceExhausted (the decoder hit its memory, CPU
/// or time limit), Internal (the decoder program is missing or broke the protocol).
Result<Mesh> decode_draco_sandboxed(std::string_view bytes, const ReadLimits& read_limits,
                                    const SandboxLimits& limits = {});

/// Path of the decoder program (next to the running executable, or $DEFORMD_DECODE).
std::string decoder_path();

/// The decoder program's main: confines itself with install_decoder_seccomp(), reads a Draco
/// buffer on stdin, writes decoder_reply() of it on stdout. Exit status 0, or 1 when stdout
/// fails, or 2 when there is nothing to answer, or 3 when the filter cannot be installed.
/// `after_sandbox` (tests only) runs once the filter is in place, before the input is read.
int decoder_main(void (*after_sandbox)() = nullptr);

/// Confines the calling process for good: no new privileges, and a seccomp filter allowing only
/// what decoding needs (read on stdin, write on stdout and stderr, memory that is never
/// executable, futexes, the clock, getrandom, exit, and abort() on itself). Any other system
/// call kills the process (SIGSYS), which decode_draco_sandboxed reports as InvalidArgument.
/// False, with the reason, when the kernel refuses the filter.
bool install_decoder_seccomp(std::string* error);

// The two halves of the protocol, callable in-process (tests/fuzz/fuzz_draco_upload runs both
// on hostile bytes). On the decoder's stdout: "DRCOK\0\0\0", u64 #V, u64 #F, then #V x 3 doubles
// and #F x 3 int32 (host byte order); or "DRCERR\0\0", u32 ErrorCode, then the message.

/// What the decoder program answers to one input: read_mesh(input, Draco) with the default
/// ReadLimits, encoded as above (the address-space and CPU limits are the parent's, set on the
/// process). Empty when the decode gives something the protocol cannot carry.
std::string decoder_reply(std::string_view input);

/// The parent's reading of the decoder's answer (`exit_status` as from waitpid, for the
/// message). The decoder may have been taken over by the input, so the answer is untrusted:
/// a mesh comes back only when the sizes match `read_limits` and the data exactly, and when it
/// keeps read_mesh's contract (vertices and faces, finite positions, face ids in range).
/// Errors: InvalidArgument or ResourceExhausted (the decoder's error, with its message, or a
/// stand-in when it gave none), Internal (an answer that breaks the protocol or the contract).
Result<Mesh> parse_decoder_reply(std::string_view reply, const ReadLimits& read_limits,
                                 int exit_status);

}  // namespace deform::server
