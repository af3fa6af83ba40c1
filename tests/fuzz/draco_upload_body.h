// Body of fuzz_draco_upload, shared with the corpus regression test
// (tests/fuzz_regression_test.cpp).
//
// Uploaded Draco is decoded in a child process (server/draco_sandbox.h); this runs, in
// process, the two parts of that path that see attacker-controlled bytes:
//  (a) the child's work: decoder_reply(input) (read_mesh, Draco, the child's ReadLimits), whose
//      answer the parent must then read back as the same mesh or the same error;
//  (b) the parent's reading of an answer, with the input itself as the answer: a child the
//      input took over can write anything, and the parent must still return only a mesh that
//      keeps read_mesh's contract (or an error that says why).
// Out-of-memory inside the decoder counts as the child dying under its address-space limit
// when the sanitizer allocator is told to fail (ASAN_OPTIONS=allocator_may_return_null=1).
#pragma once

#include <cstddef>
#include <cstdint>

namespace deform::fuzz {

/// Returns 0; aborts with a "fuzz finding" message when a contract breaks.
int draco_upload_one(const std::uint8_t* data, std::size_t size);

}  // namespace deform::fuzz
