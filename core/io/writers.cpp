// OBJ, OFF, PLY, MEDIT and binary STL writers. Text numbers use std::to_chars: the shortest text
// that reads back as the same double when precision >= 17, else `precision` significant
// digits.
#include <Eigen/Geometry>
#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <string>

#include "io/io_detail.h"

namespace deform::detail {
namespace {

class TextOut {
 public:
  explicit TextOut(int precision) : precision_(precision) {}
  void reserve(std::size_t n) { s_.reserve(n); }
  TextOut& str(std::string_view v) {
    s_.append(v);
    return *this;
  }
  TextOut& ch(char c) {
    s_.push_back(c);
    return *this;
  }
  TextOut& num(double v) {
    append_number(s_, v, precision_);
    return *this;
  }
  TextOut& num(long long v) {
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    s_.append(buf, r.ptr);
    return *this;
  }
  std::string take() { return std::move(s_); }

 private:
  std::string s_;
  int precision_;
};

template <class T>
void put_le(std::string& s, T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  s.append(reinterpret_cast<const char*>(b), sizeof(T));
}

// The body OFF and ascii PLY share: "x y z" per vertex, then "n i0 ... i(n-1)" per face.
void put_vertex_and_face_lines(const Eigen::MatrixX3d& V, const FaceView& F, TextOut& out) {
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    out.num(V(i, 0)).ch(' ').num(V(i, 1)).ch(' ').num(V(i, 2)).ch('\n');
  for (Eigen::Index f = 0; f < F.size(); ++f) {
    const int n = F.corner_count(f);
    out.num(static_cast<long long>(n));
    for (int k = 0; k < n; ++k) out.ch(' ').num(static_cast<long long>(F.id(f, k)));
    out.ch('\n');
  }
}

}  // namespace

std::string write_obj(const Eigen::MatrixX3d& V, const FaceView& F, const WriteOptions& options) {
  TextOut out(options.precision);
  out.reserve(static_cast<std::size_t>(V.rows()) * 40 + static_cast<std::size_t>(F.size()) * 24);
  out.str("# written by deform\n");
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    out.str("v ").num(V(i, 0)).ch(' ').num(V(i, 1)).ch(' ').num(V(i, 2)).ch('\n');
  for (Eigen::Index f = 0; f < F.size(); ++f) {
    out.ch('f');
    for (int k = 0, n = F.corner_count(f); k < n; ++k) out.ch(' ').num(F.id(f, k) + 1LL);
    out.ch('\n');
  }
  return out.take();
}

std::string write_off(const Eigen::MatrixX3d& V, const FaceView& F, const WriteOptions& options) {
  TextOut out(options.precision);
  out.reserve(static_cast<std::size_t>(V.rows()) * 40 + static_cast<std::size_t>(F.size()) * 24);
  out.str("OFF\n")
      .num(static_cast<long long>(V.rows()))
      .ch(' ')
      .num(static_cast<long long>(F.size()))
      .str(" 0\n");
  put_vertex_and_face_lines(V, F, out);
  return out.take();
}

std::string write_ply(const Eigen::MatrixX3d& V, const FaceView& F, const WriteOptions& options) {
  // A corner count above 255 does not fit the usual uchar count.
  const bool wide = F.max_corner_count() > 255;
  TextOut out(options.precision);
  out.str("ply\nformat ")
      .str(options.binary ? "binary_little_endian" : "ascii")
      .str(" 1.0\ncomment written by deform\nelement vertex ")
      .num(static_cast<long long>(V.rows()))
      .str("\nproperty double x\nproperty double y\nproperty double z\nelement face ")
      .num(static_cast<long long>(F.size()))
      .str(wide ? "\nproperty list int int vertex_indices\nend_header\n"
                : "\nproperty list uchar int vertex_indices\nend_header\n");
  if (!options.binary) {
    put_vertex_and_face_lines(V, F, out);
    return out.take();
  }
  std::string s = out.take();
  s.reserve(s.size() + static_cast<std::size_t>(V.rows()) * 24 +
            static_cast<std::size_t>(F.size()) * 13);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int k = 0; k < 3; ++k) put_le<double>(s, V(i, k));
  for (Eigen::Index f = 0; f < F.size(); ++f) {
    const int n = F.corner_count(f);
    if (wide) {
      put_le<std::int32_t>(s, n);
    } else {
      s.push_back(static_cast<char>(static_cast<unsigned char>(n)));
    }
    for (int k = 0; k < n; ++k) put_le<std::int32_t>(s, F.id(f, k));
  }
  return s;
}

std::string write_medit(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                        const Eigen::MatrixX4i& T, const WriteOptions& options) {
  TextOut out(options.precision);
  out.reserve(static_cast<std::size_t>(V.rows()) * 42 + static_cast<std::size_t>(F.rows()) * 24 +
              static_cast<std::size_t>(T.rows()) * 30);
  out.str("MeshVersionFormatted 1\nDimension 3\nVertices\n")
      .num(static_cast<long long>(V.rows()))
      .ch('\n');
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    out.num(V(i, 0)).ch(' ').num(V(i, 1)).ch(' ').num(V(i, 2)).str(" 0\n");
  if (F.rows() > 0) {
    out.str("Triangles\n").num(static_cast<long long>(F.rows())).ch('\n');
    for (Eigen::Index i = 0; i < F.rows(); ++i)
      out.num(F(i, 0) + 1LL).ch(' ').num(F(i, 1) + 1LL).ch(' ').num(F(i, 2) + 1LL).str(" 0\n");
  }
  if (T.rows() > 0) {
    out.str("Tetrahedra\n").num(static_cast<long long>(T.rows())).ch('\n');
    for (Eigen::Index i = 0; i < T.rows(); ++i)
      out.num(T(i, 0) + 1LL)
          .ch(' ')
          .num(T(i, 1) + 1LL)
          .ch(' ')
          .num(T(i, 2) + 1LL)
          .ch(' ')
          .num(T(i, 3) + 1LL)
          .str(" 0\n");
  }
  out.str("End\n");
  return out.take();
}

std::string write_stl(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F) {
  std::string s(80, '\0');
  const char header[] = "binary STL written by deform";
  std::memcpy(s.data(), header, sizeof header - 1);
  s.reserve(84 + static_cast<std::size_t>(F.rows()) * 50);
  put_le<std::uint32_t>(s, static_cast<std::uint32_t>(F.rows()));
  for (Eigen::Index i = 0; i < F.rows(); ++i) {
    const Eigen::Vector3d a = V.row(F(i, 0)).transpose();
    const Eigen::Vector3d b = V.row(F(i, 1)).transpose();
    const Eigen::Vector3d c = V.row(F(i, 2)).transpose();
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    if (len > 0) n /= len;
    for (int k = 0; k < 3; ++k) put_le<float>(s, static_cast<float>(n[k]));
    for (const Eigen::Vector3d* p : {&a, &b, &c})
      for (int k = 0; k < 3; ++k) put_le<float>(s, static_cast<float>((*p)[k]));
    put_le<std::uint16_t>(s, 0);
  }
  return s;
}

}  // namespace deform::detail
