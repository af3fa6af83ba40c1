// Helpers shared by the mesh reader tests (tests/core/io): one reader per format, the error
// matcher, the triangle mesh
// of a successful read, binary fields in a chosen byte order, and seeded garbage bytes.
#pragma once

#include <gtest/gtest.h>

#include <bit>
#include <cstddef>
#include <cstring>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "io/mesh_io.h"

namespace deform::testing {

/// `bytes` read as one format (the reader under test), with `limits`.
inline Result<Mesh> obj(std::string_view bytes, const ReadLimits& limits = {}) {
  return read_mesh(bytes, MeshFormat::Obj, limits);
}
inline Result<Mesh> off(std::string_view bytes, const ReadLimits& limits = {}) {
  return read_mesh(bytes, MeshFormat::Off, limits);
}
inline Result<Mesh> ply(std::string_view bytes, const ReadLimits& limits = {}) {
  return read_mesh(bytes, MeshFormat::Ply, limits);
}
inline Result<Mesh> stl(std::string_view bytes, const ReadLimits& limits = {}) {
  return read_mesh(bytes, MeshFormat::Stl, limits);
}
inline Result<Mesh> medit(std::string_view bytes, const ReadLimits& limits = {}) {
  return read_mesh(bytes, MeshFormat::Medit, limits);
}

/// Passes when `r` failed with `code` and its message contains every needle.
inline ::testing::AssertionResult fails_with(const Result<Mesh>& r, ErrorCode code,
                                             std::initializer_list<std::string_view> needles) {
  if (r.is_ok()) return ::testing::AssertionFailure() << "read succeeded";
  if (r.status().code() != code)
    return ::testing::AssertionFailure() << "wrong code: " << r.status().to_string();
  for (std::string_view n : needles)
    if (r.status().message().find(n) == std::string::npos)
      return ::testing::AssertionFailure() << "'" << n << "' not in: " << r.status().message();
  return ::testing::AssertionSuccess() << r.status().to_string();
}

/// The triangle mesh of a successful read.
inline const TriangleMesh& tri(const Result<Mesh>& r) {
  return std::get<TriangleMesh>(r.value());
}

/// Appends `v` in the given byte order (little-endian by default).
template <class T>
void put(std::string& s, T v, bool big_endian = false) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big))
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  s.append(reinterpret_cast<const char*>(b), sizeof(T));
}

/// Appends `count` pseudo-random bytes: the top byte of each step of a linear congruential
/// generator whose state `x` carries over between calls.
inline void append_garbage(std::string& s, unsigned& x, int count) {
  for (int i = 0; i < count; ++i) {
    x = x * 1103515245u + 12345u;
    s.push_back(static_cast<char>(x >> 24));
  }
}

/// `prefix` followed by `count` pseudo-random bytes from the generator seeded with `seed`.
inline std::string garbage(std::string prefix, unsigned seed, int count) {
  append_garbage(prefix, seed, count);
  return prefix;
}

}  // namespace deform::testing
