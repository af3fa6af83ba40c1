#include "deform/arap_kernels.h"

#include <cstddef>

#include "common/kernel_isa.h"
#include "deform/rotation_fit_inline.h"

namespace deform::arap_kernels {
namespace {

using rotation_detail::D4;

// Rows of three are read and written as four doubles (load4/store4): the fourth lane is junk
// that no result depends on (reads stay inside the padded arrays, see arap_kernels.h; writes are
// overwritten by the next row, or land on the face's own last slot).
using rotation_detail::load4;
using rotation_detail::store4;
using rotation_detail::transpose4;

// Column s of C_f = d1 v1[s] + d2 v2[s]: C_f^T row-major, three rows of four (lane 3 junk).
DEFORM_ALWAYS_INLINE void covariances_body(const FaceTables& t, const double* x, int begin, int end,
                                           double* out) {
  const int* Fx = t.Fx;
  for (int f = begin; f < end; ++f) {
    const D4 x0 = load4(x + Fx[3 * f]);
    const D4 d1 = load4(x + Fx[3 * f + 1]) - x0;
    const D4 d2 = load4(x + Fx[3 * f + 2]) - x0;
    const double* v = t.corner + 6 * f;
    const D4 c0 = d1 * v[0] + d2 * v[3];
    const D4 c1 = d1 * v[1] + d2 * v[4];
    const D4 c2 = d1 * v[2] + d2 * v[5];
    double* o = out + kFaceStride * f;
    store4(o, c0);
    store4(o + 3, c1);
    store4(o + 6, c2);
    // sum_k w_k |d_k|^2 = ||C_f||^2 / area (C_f = area * J P_f, see arap.h).
    const D4 sq = c0 * c0 + c1 * c1 + c2 * c2;
    o[9] = (sq[0] + sq[1] + sq[2]) * t.inv_area[f];
  }
}

// S_i^T (as the faces hold C_f^T) and the energy terms q of the faces around i.
DEFORM_ALWAYS_INLINE void sum_faces(const FaceTables& t, const double* face, int i, double* S,
                                    double& q) {
  for (int k = 0; k < 9; ++k) S[k] = 0;
  q = 0;
  for (int p = t.inc_ptr[i]; p < t.inc_ptr[i + 1]; ++p) {
    const double* c = face + t.inc_face[p];
    for (int k = 0; k < 9; ++k) S[k] += c[k];
    q += c[9];
  }
}

// The sums S_i^T of vertices i .. i + 3 in the four-lane fit's layout (entry k of the four
// vertices in s[k]) and their energy terms q: each vertex's sums as three vectors (entries 0-3,
// 4-7, then 8 and q), transposed to the lanes.
DEFORM_ALWAYS_INLINE void sum_faces4(const FaceTables& t, const double* face, int i, D4* s, D4& q) {
  D4 a[4], b[4], c[4];
  for (int l = 0; l < 4; ++l) {
    a[l] = b[l] = c[l] = D4{0, 0, 0, 0};
    for (int p = t.inc_ptr[i + l]; p < t.inc_ptr[i + l + 1]; ++p) {
      const double* f = face + t.inc_face[p];
      a[l] += load4(f);
      b[l] += load4(f + 4);
      // Entries 8 and 9 only: a four-wide read would reach into the next face, which another
      // thread may be writing (ArapDeformer::blockwise).
      c[l] += D4{f[8], f[9], 0, 0};
    }
  }
  transpose4(a, s);
  transpose4(b, s + 4);
  D4 s8q[4];
  transpose4(c, s8q);
  s[8] = s8q[0];
  q = s8q[1];
}

// Vertices in pairs of groups of four through the four-lane fit, the two groups' Newton
// iterations run together (rotation_detail::fit4_newton); then one group of four, and the rest
// (< 4, at the end of the range) one by one. Ranges start at multiples of 8 (kBlock), so the
// grouping is fixed by the mesh. The fit of S^T is R^T (tr(R^T S) = tr(R S^T)): R holds the
// transposed rotations.
DEFORM_ALWAYS_INLINE double rotations_body(const FaceTables& t, const double* face, int begin,
                                           int end, double* R) {
  using rotation_detail::Fit4;
  double e = 0;
  int i = begin;
  for (; i + 8 <= end; i += 8) {
    D4 s[2][9], q[2];
    Fit4 f[2];
    for (int g = 0; g < 2; ++g) {
      sum_faces4(t, face, i + 4 * g, s[g], q[g]);
      rotation_detail::fit4_start(s[g], R + 9 * (i + 4 * g), f[g]);
    }
    rotation_detail::fit4_newton<2>(f);
    for (int g = 0; g < 2; ++g) {
      double tr[4];
      rotation_detail::fit4_finish(s[g], f[g], R + 9 * (i + 4 * g), tr);
      for (int l = 0; l < 4; ++l) e += q[g][l] + t.rest[i + 4 * g + l] - 2.0 * tr[l];
    }
  }
  for (; i + 4 <= end; i += 4) {
    D4 s[9], q;
    sum_faces4(t, face, i, s, q);
    double tr[4];
    rotation_detail::refit4(s, R + 9 * i, tr);
    for (int l = 0; l < 4; ++l) e += q[l] + t.rest[i + l] - 2.0 * tr[l];
  }
  for (; i < end; ++i) {
    double S[9], q;
    sum_faces(t, face, i, S, q);
    const double tr = rotation_detail::refit(S, R + 9 * i);
    e += q + t.rest[i] - 2.0 * tr;
  }
  return e;
}

// (R_a + R_b + R_c) v = sum_s v[s] (row s of the sum of the R^T).
DEFORM_ALWAYS_INLINE void rotated_corners_body(const FaceTables& t, const double* R, int begin,
                                               int end, double* out) {
  const int* Fx = t.Fx;
  for (int f = begin; f < end; ++f) {
    const double* Ra = R + 3 * static_cast<std::ptrdiff_t>(Fx[3 * f]);
    const double* Rb = R + 3 * static_cast<std::ptrdiff_t>(Fx[3 * f + 1]);
    const double* Rc = R + 3 * static_cast<std::ptrdiff_t>(Fx[3 * f + 2]);
    const D4 r0 = load4(Ra) + load4(Rb) + load4(Rc);
    const D4 r1 = load4(Ra + 3) + load4(Rb + 3) + load4(Rc + 3);
    const D4 r2 = load4(Ra + 6) + load4(Rb + 6) + load4(Rc + 6);
    const double* v1 = t.corner + 6 * f;
    const double* v2 = v1 + 3;
    const D4 w1 = r0 * v1[0] + r1 * v1[1] + r2 * v1[2];
    const D4 w2 = r0 * v2[0] + r1 * v2[1] + r2 * v2[2];
    double* o = out + kFaceStride * f;
    store4(o, -(w1 + w2));  // corner 0: v0 = -(v1 + v2)
    store4(o + 3, w1);
    store4(o + 6, w2);
  }
}

DEFORM_ALWAYS_INLINE void rhs_body(const FaceTables& t, const double* face, const int* uv,
                                   int begin, int end, double* B0, double* B1, double* B2) {
  for (int r = begin; r < end; ++r) {
    const int j = uv[r];
    D4 b = {0, 0, 0, 0};
    for (int p = t.inc_ptr[j]; p < t.inc_ptr[j + 1]; ++p) b += load4(face + t.inc_corner[p]);
    B0[r] = b[0] * (1.0 / 3.0);
    B1[r] = b[1] * (1.0 / 3.0);
    B2[r] = b[2] * (1.0 / 3.0);
  }
}

void covariances_generic(const FaceTables& t, const double* x, int b, int e, double* o) {
  covariances_body(t, x, b, e, o);
}
double rotations_generic(const FaceTables& t, const double* face, int b, int e, double* R) {
  return rotations_body(t, face, b, e, R);
}
void rotated_corners_generic(const FaceTables& t, const double* R, int b, int e, double* o) {
  rotated_corners_body(t, R, b, e, o);
}
void rhs_generic(const FaceTables& t, const double* face, const int* uv, int b, int e, double* B0,
                 double* B1, double* B2) {
  rhs_body(t, face, uv, b, e, B0, B1, B2);
}

#if DEFORM_HAVE_AVX2_KERNELS
DEFORM_TARGET_AVX2 void covariances_avx2(const FaceTables& t, const double* x, int b, int e,
                                         double* o) {
  covariances_body(t, x, b, e, o);
}
DEFORM_TARGET_AVX2 double rotations_avx2(const FaceTables& t, const double* face, int b, int e,
                                         double* R) {
  return rotations_body(t, face, b, e, R);
}
DEFORM_TARGET_AVX2 void rotated_corners_avx2(const FaceTables& t, const double* R, int b, int e,
                                             double* o) {
  rotated_corners_body(t, R, b, e, o);
}
DEFORM_TARGET_AVX2 void rhs_avx2(const FaceTables& t, const double* face, const int* uv, int b,
                                 int e, double* B0, double* B1, double* B2) {
  rhs_body(t, face, uv, b, e, B0, B1, B2);
}
inline bool avx2() {
  return kernel_isa() == KernelIsa::Avx2Fma;
}
#else
inline bool avx2() {
  return false;
}
#define covariances_avx2 covariances_generic
#define rotations_avx2 rotations_generic
#define rotated_corners_avx2 rotated_corners_generic
#define rhs_avx2 rhs_generic
#endif

}  // namespace

void face_covariances(const FaceTables& t, const double* x, int begin, int end, double* out) {
  (avx2() ? covariances_avx2 : covariances_generic)(t, x, begin, end, out);
}

double vertex_rotations(const FaceTables& t, const double* face, int begin, int end, double* R) {
  return (avx2() ? rotations_avx2 : rotations_generic)(t, face, begin, end, R);
}

void face_rotated_corners(const FaceTables& t, const double* R, int begin, int end, double* out) {
  (avx2() ? rotated_corners_avx2 : rotated_corners_generic)(t, R, begin, end, out);
}

void vertex_rhs(const FaceTables& t, const double* face, const int* uv, int begin, int end,
                double* B0, double* B1, double* B2) {
  (avx2() ? rhs_avx2 : rhs_generic)(t, face, uv, begin, end, B0, B1, B2);
}

}  // namespace deform::arap_kernels
