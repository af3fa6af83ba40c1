// Index types in core/: one convention.
//
// Indices and counts in numeric code (vertex, face, slot, row and entry numbers, and the loop
// variables over them) are Eigen::Index: signed, as Eigen's own sizes and subscripts are, so
// that differences and reverse loops need no care and Eigen calls take them as they are. Tables
// that store ids keep their element type (int in most: half the memory of a 64-bit index, and
// what CHOLMOD and the kernels read); an id read from one is used as an index directly, and an
// int loop variable over such a table indexes the same way. Where an offset is a product that
// may pass 2^31 (9 p, 3 i + k), the index it is computed from is an Eigen::Index, so that the
// product is 64-bit without a cast (the hot kernels, whose loop widths are tuned, keep theirs).
//
// A subscript takes the non-negative index as it is: std::vector's operator[] converts it to
// size_type exactly (the same machine code as a static_cast, which would only repeat what the
// compiler does). Where an index meets the standard library's unsigned sizes as a value (a
// count that sizes a container or an allocation, a size() used as a bound next to signed
// indices), it is converted once, at that boundary, with these helpers:
//   to_size(i)   Eigen::Index (or int) -> std::size_t, for a count that sizes a container
//   to_index(n)  std::size_t -> Eigen::Index, for a container's size() used as a bound
#pragma once

#include <Eigen/Core>
#include <cassert>
#include <cstddef>
#include <limits>

namespace deform {

/// A non-negative index or count as a std::size_t (a container size or an allocation).
constexpr std::size_t to_size(Eigen::Index i) {
  assert(i >= 0);
  return static_cast<std::size_t>(i);
}

/// A container size as an Eigen::Index (a loop bound next to signed indices).
constexpr Eigen::Index to_index(std::size_t n) {
  assert(n <= static_cast<std::size_t>(std::numeric_limits<Eigen::Index>::max()));
  return static_cast<Eigen::Index>(n);
}

}  // namespace deform
