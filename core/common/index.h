// Index types in core/: one convention.
//
// Indices and counts in numeric code (vertex, face, slot, row and entry numbers, loop
// variables over them) are Eigen::Index: signed, as Eigen's own sizes and subscripts are, so
// that differences and reverse loops need no care and Eigen calls take them as they are. The
// tables that store ids keep their own element type (int in most: half the memory of a 64-bit
// index, and what CHOLMOD and the kernels read); an int read from one is an Eigen::Index
// without a cast. Subscripting a std::vector or a LargeVector with a signed index is the
// same implicit conversion as with an int.
//
// Where an index meets the standard library's unsigned sizes (a size() to loop to, the size
// of an allocation), convert once, at that boundary, with these two helpers rather than a
// static_cast at every use:
//   to_size(i)   Eigen::Index -> std::size_t, for a count that sizes a container
//   to_index(n)  std::size_t -> Eigen::Index, for a container's size() used as a bound
#pragma once

#include <Eigen/Core>
#include <cassert>
#include <cstddef>
#include <limits>

namespace deform {

/// A non-negative index or count as a std::size_t (a container size or allocation).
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
