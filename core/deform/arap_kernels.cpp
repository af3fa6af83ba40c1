#include "deform/arap_kernels.h"

#include "common/kernel_isa.h"
#include "deform/rotation_fit_inline.h"

namespace deform::arap_kernels {
namespace {

DEFORM_ALWAYS_INLINE void covariances_body(const FaceTables& t, const double* x, int begin,
                                           int end, double* out) {
  const int* F = t.F;
  for (int f = begin; f < end; ++f) {
    const double* x0 = x + 3 * F[3 * f];
    const double* x1 = x + 3 * F[3 * f + 1];
    const double* x2 = x + 3 * F[3 * f + 2];
    const double* v = t.corner + 6 * f;
    const double d1[3] = {x1[0] - x0[0], x1[1] - x0[1], x1[2] - x0[2]};
    const double d2[3] = {x2[0] - x0[0], x2[1] - x0[1], x2[2] - x0[2]};
    double* o = out + kFaceStride * f;
    double c2 = 0;
    for (int r = 0; r < 3; ++r) {
      for (int s = 0; s < 3; ++s) {
        const double c = d1[r] * v[s] + d2[r] * v[3 + s];
        o[3 * r + s] = c;
        c2 += c * c;
      }
    }
    // sum_k w_k |d_k|^2 = ||C_f||^2 / area (C_f = area * J P_f, see arap.h).
    o[9] = c2 * t.inv_area[f];
  }
}

DEFORM_ALWAYS_INLINE void sum_faces(const FaceTables& t, const double* face, int i, double* S,
                                    double& q) {
  for (int k = 0; k < 9; ++k) S[k] = 0;
  q = 0;
  for (int p = t.inc_ptr[i]; p < t.inc_ptr[i + 1]; ++p) {
    const double* c = face + kFaceStride * (t.inc[p] / 3);
    for (int k = 0; k < 9; ++k) S[k] += c[k];
    q += c[9];
  }
}

// Groups of four vertices through the four-lane fit; the rest (< 4, at the end of the range)
// one by one. Ranges start at multiples of 4 (kBlock), so the grouping is fixed by the mesh.
DEFORM_ALWAYS_INLINE double rotations_body(const FaceTables& t, const double* face, int begin,
                                           int end, double* R) {
  double e = 0;
  int i = begin;
  for (; i + 4 <= end; i += 4) {
    double S[36], q[4], tr[4];
    for (int l = 0; l < 4; ++l) sum_faces(t, face, i + l, S + 9 * l, q[l]);
    rotation_detail::refit4(S, R + 9 * i, tr);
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

DEFORM_ALWAYS_INLINE void rotated_corners_body(const FaceTables& t, const double* R, int begin,
                                               int end, double* out) {
  const int* F = t.F;
  for (int f = begin; f < end; ++f) {
    const double* Ra = R + 9 * F[3 * f];
    const double* Rb = R + 9 * F[3 * f + 1];
    const double* Rc = R + 9 * F[3 * f + 2];
    double Rs[9];
    for (int k = 0; k < 9; ++k) Rs[k] = Ra[k] + Rb[k] + Rc[k];
    const double* v1 = t.corner + 6 * f;
    const double* v2 = v1 + 3;
    double* o = out + kFaceStride * f;
    for (int r = 0; r < 3; ++r) {
      const double w1 = Rs[3 * r] * v1[0] + Rs[3 * r + 1] * v1[1] + Rs[3 * r + 2] * v1[2];
      const double w2 = Rs[3 * r] * v2[0] + Rs[3 * r + 1] * v2[1] + Rs[3 * r + 2] * v2[2];
      o[r] = -(w1 + w2);  // corner 0: v0 = -(v1 + v2)
      o[3 + r] = w1;
      o[6 + r] = w2;
    }
  }
}

DEFORM_ALWAYS_INLINE void rhs_body(const FaceTables& t, const double* face, const int* uv,
                                   int begin, int end, double* B0, double* B1, double* B2) {
  for (int r = begin; r < end; ++r) {
    const int j = uv[r];
    double b0 = 0, b1 = 0, b2 = 0;
    for (int p = t.inc_ptr[j]; p < t.inc_ptr[j + 1]; ++p) {
      const int f = t.inc[p] / 3, c = t.inc[p] - 3 * f;
      const double* w = face + kFaceStride * f + 3 * c;
      b0 += w[0], b1 += w[1], b2 += w[2];
    }
    B0[r] = b0 * (1.0 / 3.0);
    B1[r] = b1 * (1.0 / 3.0);
    B2[r] = b2 * (1.0 / 3.0);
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
void rhs_generic(const FaceTables& t, const double* face, const int* uv, int b, int e,
                 double* B0, double* B1, double* B2) {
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
inline bool avx2() { return kernel_isa() == KernelIsa::Avx2Fma; }
#else
inline bool avx2() { return false; }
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
