// The bodies of rotation_fit.h's fits as always-inline functions, so that kernels compiled for
// several instruction sets (arap_kernels.cpp) get them inlined and compiled for their own target.
// Only the rare SVD fallback stays out of line. Include from .cpp files only.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "common/kernel_isa.h"
#include "deform/rotation_fit.h"

// The vector types below never cross a call (everything using them is inlined), so GCC's notes
// on their calling convention are moot; GCC reports them at the end of the including file, hence
// no push/pop.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace deform::rotation_detail {

/// JacobiSVD fallback of the fit (rotation_fit.cpp), row-major arrays.
void svd_rotation(const double S[9], double R[9]);

// Relative size below which the adjugate column is too inaccurate to give the eigenvector:
// the largest diagonal cofactor of N - lambda I is mu * q_i^2 with mu the product of the three
// other eigenvalue gaps, and an absolute error of order eps * lambda^3.
constexpr double kMinRelativeCofactor = 1e-9;

// The adjugate of a symmetric 4x4 matrix A (upper triangle aij): symmetric too, so ten entries,
// from the twelve 2x2 minors of rows (0, 1) and (2, 3) (Laplace expansion by complementary
// minors) instead of sixteen 3x3 determinants. Column k of adj(A) is (a0k, a1k, a2k, a3k), and
// the diagonal entries are the diagonal cofactors.
template <class T>
struct SymmetricAdjugate4 {
  T a00, a01, a02, a03, a11, a12, a13, a22, a23, a33;
};

template <class T>
DEFORM_ALWAYS_INLINE SymmetricAdjugate4<T> symmetric_adjugate(T a00, T a01, T a02, T a03, T a11,
                                                              T a12, T a13, T a22, T a23, T a33) {
  // Minors of rows (0, 1): s_ij = columns (i, j); of rows (2, 3): r_ij.
  const T s01 = a00 * a11 - a01 * a01, s02 = a00 * a12 - a02 * a01, s03 = a00 * a13 - a03 * a01;
  const T s12 = a01 * a12 - a02 * a11, s13 = a01 * a13 - a03 * a11, s23 = a02 * a13 - a03 * a12;
  const T r01 = a02 * a13 - a12 * a03, r02 = a02 * a23 - a22 * a03, r03 = a02 * a33 - a23 * a03;
  const T r12 = a12 * a23 - a22 * a13, r13 = a12 * a33 - a23 * a13, r23 = a22 * a33 - a23 * a23;
  SymmetricAdjugate4<T> j;
  j.a00 = a11 * r23 - a12 * r13 + a13 * r12;
  j.a11 = a00 * r23 - a02 * r03 + a03 * r02;
  j.a22 = a03 * s13 - a13 * s03 + a33 * s01;
  j.a33 = a02 * s12 - a12 * s02 + a22 * s01;
  j.a01 = -a01 * r23 + a02 * r13 - a03 * r12;
  j.a02 = a01 * r13 - a11 * r03 + a13 * r01;
  j.a03 = -a01 * r12 + a11 * r02 - a12 * r01;
  j.a12 = -a03 * s23 + a23 * s03 - a33 * s02;
  j.a13 = a02 * s23 - a22 * s03 + a23 * s02;
  j.a23 = -a02 * s13 + a12 * s03 - a23 * s01;
  return j;
}

// Horn's symmetric, traceless 4x4 N (Horn 1987, eq. 28) of M = S^T (scaled: ns2 = ||M||^2) and
// the coefficients of its characteristic polynomial P(l) = l^4 + c2 l^2 + c1 l + c0: c2 =
// -2 ||M||^2, c1 = -8 det M, c0 = det N. T = double or a vector of doubles.
template <class T>
struct HornQuartic {
  T n00, n01, n02, n03, n11, n12, n13, n22, n23, n33;
  T c0, c1, c2;
};

template <class T>
DEFORM_ALWAYS_INLINE HornQuartic<T> horn_quartic(T xx, T xy, T xz, T yx, T yy, T yz, T zx, T zy,
                                                 T zz, T ns2) {
  HornQuartic<T> h;
  h.n00 = xx + yy + zz, h.n01 = yz - zy, h.n02 = zx - xz, h.n03 = xy - yx;
  h.n11 = xx - yy - zz, h.n12 = xy + yx, h.n13 = zx + xz;
  h.n22 = -xx + yy - zz, h.n23 = yz + zy;
  h.n33 = -xx - yy + zz;
  const T detM = xx * (yy * zz - yz * zy) - xy * (yx * zz - yz * zx) + xz * (yx * zy - yy * zx);
  h.c2 = -2.0 * ns2;
  h.c1 = -8.0 * detM;
  // det N by 2x2 minors of rows (0,1) and (2,3).
  const T a0 = h.n00 * h.n11 - h.n01 * h.n01, a1 = h.n00 * h.n12 - h.n02 * h.n01,
          a2 = h.n00 * h.n13 - h.n03 * h.n01;
  const T a3 = h.n01 * h.n12 - h.n02 * h.n11, a4 = h.n01 * h.n13 - h.n03 * h.n11,
          a5 = h.n02 * h.n13 - h.n03 * h.n12;
  const T b0 = h.n02 * h.n13 - h.n12 * h.n03, b1 = h.n02 * h.n23 - h.n22 * h.n03,
          b2 = h.n02 * h.n33 - h.n23 * h.n03;
  const T b3 = h.n12 * h.n23 - h.n22 * h.n13, b4 = h.n12 * h.n33 - h.n23 * h.n13,
          b5 = h.n22 * h.n33 - h.n23 * h.n23;
  h.c0 = (a0 * b5 - a1 * b4) + (a2 * b3 + a3 * b2) + (a5 * b0 - a4 * b1);
  return h;
}

// The rotation (row-major) of the quaternion (q0; q1, q2, q3) without normalizing it first: the
// entries are quadratic forms in q divided by |q|^2 (no square root).
template <class T>
DEFORM_ALWAYS_INLINE void quaternion_rotation(T q0, T q1, T q2, T q3, T* R) {
  const T ww = q0 * q0, xq = q1 * q1, yq = q2 * q2, zq = q3 * q3;
  const T inv = 1.0 / ((ww + xq) + (yq + zq));
  const T inv2 = 2.0 * inv;
  const T wx = q0 * q1, wy = q0 * q2, wz = q0 * q3;
  const T xy2 = q1 * q2, xz2 = q1 * q3, yz2 = q2 * q3;
  R[0] = (ww + xq - yq - zq) * inv;
  R[1] = (xy2 - wz) * inv2;
  R[2] = (xz2 + wy) * inv2;
  R[3] = (xy2 + wz) * inv2;
  R[4] = (ww - xq + yq - zq) * inv;
  R[5] = (yz2 - wx) * inv2;
  R[6] = (xz2 - wy) * inv2;
  R[7] = (yz2 + wx) * inv2;
  R[8] = (ww - xq - yq + zq) * inv;
}

// sum_k a[k] b[k] of two 3x3 (row-major doubles, or SoA lanes: vectors), as a tree (depth 4
// instead of a chain of 9 dependent multiply-adds: these sums are on the critical path of a
// fit), in one order shared by fit(), refit() and refit4().
template <class T>
DEFORM_ALWAYS_INLINE T dot9(const T* a, const T* b) {
  const T p0 = a[0] * b[0] + a[1] * b[1], p1 = a[2] * b[2] + a[3] * b[3];
  const T p2 = a[4] * b[4] + a[5] * b[5], p3 = a[6] * b[6] + a[7] * b[7];
  return ((p0 + p1) + (p2 + p3)) + a[8] * b[8];
}
template <class T>
DEFORM_ALWAYS_INLINE T frobenius2(const T* S) {
  return dot9(S, S);
}

// The fit, with an optional lower bound `lower` <= lambda_max (in units of S; <= 0 when none).
DEFORM_ALWAYS_INLINE RotationFitPath fit(const double S[9], double R[9], double lower) {
  // Horn's M = sum source target^T = S^T (source = rest edge, target = deformed edge):
  // M(a, b) = S(b, a).
  const double Sxx = S[0], Sxy = S[3], Sxz = S[6];
  const double Syx = S[1], Syy = S[4], Syz = S[7];
  const double Szx = S[2], Szy = S[5], Szz = S[8];

  const double norm2 = frobenius2(S);
  if (!(norm2 > 0) || !std::isfinite(norm2)) {
    for (int k = 0; k < 9; ++k) R[k] = (k % 4 == 0) ? 1.0 : 0.0;
    return RotationFitPath::Zero;
  }
  // Scale by a power of two (exact, and no sqrt/division on the critical path) to a Frobenius
  // norm^2 ns2 in [1, 4): keeps the quartic's coefficients O(1) for any unit of S.
  // Exponent from the bits (normal numbers; frexp otherwise): norm2 = m 2^e with m in [1, 2).
  const std::uint64_t bits = std::bit_cast<std::uint64_t>(norm2);
  int e = static_cast<int>((bits >> 52) & 0x7ff) - 1023;
  if (e == -1023) {
    std::frexp(norm2, &e);
    --e;
  }
  const int half = e >= 0 ? e / 2 : -((1 - e) / 2);  // floor(e / 2)
  const double s = half > -1000 && half < 1000
                       ? std::bit_cast<double>(static_cast<std::uint64_t>(1023 - half) << 52)
                       : std::ldexp(1.0, -half);
  const double ns2 = norm2 * s * s;  // exact: s is a power of two; ns2 in [1, 4)
  const double xx = Sxx * s, xy = Sxy * s, xz = Sxz * s;
  const double yx = Syx * s, yy = Syy * s, yz = Syz * s;
  const double zx = Szx * s, zy = Szy * s, zz = Szz * s;

  // N (Horn 1987, eq. 28) and its characteristic polynomial.
  const auto [n00, n01, n02, n03, n11, n12, n13, n22, n23, n33, c0, c1, c2] =
      horn_quartic(xx, xy, xz, yx, yy, yz, zx, zy, zz, ns2);

  // Newton from lambda_0 = sqrt(3 ns2) >= sigma_1 + sigma_2 + sigma_3 >= lambda_max. All roots
  // are real (N is symmetric), so Newton from above the largest root decreases monotonically to
  // it. A warm lower bound t (the objective of the previous rotation) gives a much closer start:
  // P'' = 12 l^2 - 4 ns2 > 0 for l^2 > ns2 / 3, so when t^2 > ns2 / 3 and P'(t) > 0, P is convex
  // and increasing on [t, inf). If P(t) < 0, its only root there is lambda_max and one Newton
  // step from t lands at or above it; if P(t) >= 0, t is at or above lambda_max already (t is
  // the objective of a rotation, at most lambda_max: t = lambda_max up to rounding, the case of a
  // converged iteration). Either way the iteration continues from above. That first step counts
  // as a Newton step for the convergence test below (its error is also quadratic in its
  // length), so a start within ~1e-8 needs no further step.
  const double t = lower * s;
  double l = 0;
  bool warm = false, converged = false;
  if (t > 0 && t * t > 0.34 * ns2 && t * t < 3.0 * ns2) {
    const double t2 = t * t;
    const double p = (t2 + c2) * t2 + c1 * t + c0;
    const double dp = 4.0 * t2 * t + 2.0 * c2 * t + c1;
    if (dp > 0) {
      const double step = p / dp;
      l = t - step;
      warm = true;
      converged = std::abs(step) <= 1e-8 * l;
    }
  }
  if (!warm) l = std::sqrt(3.0 * ns2);
  for (int it = 0; it < 60 && !converged; ++it) {
    const double l2 = l * l;
    const double p = (l2 + c2) * l2 + c1 * l + c0;
    const double dp = 4.0 * l2 * l + 2.0 * c2 * l + c1;
    if (!(dp > 0)) break;  // a (near) double root at the top: ill-conditioned
    const double step = p / dp;
    l -= step;
    // Quadratic convergence: once a step is below 1e-8 the error left is ~1e-16.
    if (std::abs(step) <= 1e-8 * l) {
      converged = true;
      break;
    }
  }
  if (!converged || !(l > 0)) {
    svd_rotation(S, R);
    return RotationFitPath::Svd;
  }

  // Adjugate of A = N - l I: pick the column whose diagonal cofactor is largest.
  const auto j =
      symmetric_adjugate(n00 - l, n01, n02, n03, n11 - l, n12, n13, n22 - l, n23, n33 - l);
  int k = 0;
  double best = std::abs(j.a00);
  if (std::abs(j.a11) > best) best = std::abs(j.a11), k = 1;
  if (std::abs(j.a22) > best) best = std::abs(j.a22), k = 2;
  if (std::abs(j.a33) > best) best = std::abs(j.a33), k = 3;
  if (!(best > kMinRelativeCofactor * l * l * l)) {
    svd_rotation(S, R);
    return RotationFitPath::Svd;
  }
  // Column k of adj(A).
  double q0, q1, q2, q3;
  switch (k) {
    case 0: q0 = j.a00, q1 = j.a01, q2 = j.a02, q3 = j.a03; break;
    case 1: q0 = j.a01, q1 = j.a11, q2 = j.a12, q3 = j.a13; break;
    case 2: q0 = j.a02, q1 = j.a12, q2 = j.a22, q3 = j.a23; break;
    default: q0 = j.a03, q1 = j.a13, q2 = j.a23, q3 = j.a33; break;
  }
  quaternion_rotation(q0, q1, q2, q3, R);
  return RotationFitPath::Quaternion;
}

DEFORM_ALWAYS_INLINE double trace_product(const double R[9], const double S[9]) {
  return dot9(R, S);
}

// Whether the previous rotation's objective beats the fit's by more than rounding: the
// objective is stationary at the optimum, so rotations 1e-8 apart differ by ~1e-16 in it, the
// rounding error of the traces. A tie within that rounding goes to the fit (the accurate
// optimum); the previous rotation is kept only when it is better by more, i.e. when the fit went
// wrong (a NaN fit included). previous - fitted > 1e-14 ||S||, compared squared (no square
// root). refit4() has the same test on lanes.
DEFORM_ALWAYS_INLINE bool better_beyond_rounding(double previous, double fitted, double norm2) {
  const double d = previous - fitted;
  return !(d <= 0.0 || d * d <= 1e-28 * norm2);
}

// refit_rotation() of rotation_fit.h.
DEFORM_ALWAYS_INLINE double refit(const double S[9], double R[9]) {
  const double previous = trace_product(R, S);
  double Q[9];
  fit(S, Q, previous);
  const double fitted = trace_product(Q, S);
  if (better_beyond_rounding(previous, fitted, frobenius2(S))) return previous;
  for (int k = 0; k < 9; ++k) R[k] = Q[k];
  return fitted;
}

// ---------------------------------------------------------------------------------------------
// Four fits at once (the ARAP local step's lanes): the same algorithm as fit() + refit() on
// vectors of four doubles (GCC/Clang vector extensions: one AVX2 register, or two SSE2 ones).
// Lanes the vector path cannot finish (S zero, non-finite or subnormal; Newton not converged; a
// small cofactor, i.e. the SVD cases) are redone by the scalar refit().

typedef double D4 __attribute__((vector_size(32)));
typedef long long L4 __attribute__((vector_size(32)));
typedef unsigned long long U4 __attribute__((vector_size(32)));

// Four consecutive doubles, unaligned.
DEFORM_ALWAYS_INLINE D4 load4(const double* p) {
  D4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
DEFORM_ALWAYS_INLINE void store4(double* p, D4 v) {
  std::memcpy(p, &v, sizeof v);
}

// out[k][l] = in[l][k] (a 4x4 transpose by shuffles).
DEFORM_ALWAYS_INLINE void transpose4(const D4* in, D4* out) {
  const D4 t0 = __builtin_shuffle(in[0], in[1], L4{0, 4, 2, 6});
  const D4 t1 = __builtin_shuffle(in[0], in[1], L4{1, 5, 3, 7});
  const D4 t2 = __builtin_shuffle(in[2], in[3], L4{0, 4, 2, 6});
  const D4 t3 = __builtin_shuffle(in[2], in[3], L4{1, 5, 3, 7});
  out[0] = __builtin_shuffle(t0, t2, L4{0, 1, 4, 5});
  out[1] = __builtin_shuffle(t1, t3, L4{0, 1, 4, 5});
  out[2] = __builtin_shuffle(t0, t2, L4{2, 3, 6, 7});
  out[3] = __builtin_shuffle(t1, t3, L4{2, 3, 6, 7});
}

DEFORM_ALWAYS_INLINE bool any4(L4 m) {
  return (m[0] | m[1] | m[2] | m[3]) != 0;
}
// better_beyond_rounding() on four lanes: a lane mask.
DEFORM_ALWAYS_INLINE L4 better_beyond_rounding(D4 previous, D4 fitted, D4 norm2) {
  const D4 d = previous - fitted;
  return ~((d <= 0.0) | (d * d <= 1e-28 * norm2));
}
DEFORM_ALWAYS_INLINE D4 abs4(D4 x) {
  return x < 0 ? -x : x;
}
DEFORM_ALWAYS_INLINE D4 sqrt4(D4 x) {
  D4 r;
  for (int l = 0; l < 4; ++l) r[l] = std::sqrt(x[l]);
  return r;
}

// refit4() in three stages, so that a caller can run the Newton iterations of several groups
// of four together (their latency chains then overlap, and they share one loop-exit branch):
// fit4_start(), fit4_newton() on one or more Fit4, fit4_finish().
//
// No scaling here: every quantity of the fit is a homogeneous polynomial in S (of degree 1 for
// lambda and the bounds, up to 3 for the adjugate's entries, 6 for |q|^2), and fit() scales S by
// an exact power of two only to keep them in range, which changes no rounding. So lanes whose
// ||S||^2 lies within 2^+-kFit4ExponentRange take the same steps unscaled, and the others (zero,
// tiny, huge, non-finite) go to the scalar path.
constexpr int kFit4ExponentRange = 300;

struct Fit4 {
  D4 r[9];  // the previous rotations, entry k of lane l in r[k][l]
  D4 previous, norm2, l;
  HornQuartic<D4> h;
  L4 fail, converged, active;
};

DEFORM_ALWAYS_INLINE void fit4_start(const D4* s, const double* R, Fit4& f) {
  // Built whole (a lane-by-lane assignment merges into the register's old value).
  for (int k = 0; k < 9; ++k) f.r[k] = D4{R[k], R[9 + k], R[18 + k], R[27 + k]};
  // The sums in fit()'s and refit()'s orders (same rounding as the scalar path).
  f.previous = dot9(f.r, s);
  f.norm2 = frobenius2(s);
  U4 bits;
  std::memcpy(&bits, &f.norm2, sizeof bits);
  const U4 biased = (bits >> 52) & 0x7ff;
  f.fail = (biased < 1023 - kFit4ExponentRange) | (biased > 1023 + kFit4ExponentRange);
  // M = S^T (see fit()): M(a, b) = s[3 b + a].
  f.h = horn_quartic(s[0], s[3], s[6], s[1], s[4], s[7], s[2], s[5], s[8], f.norm2);
  const HornQuartic<D4>& h = f.h;
  // Start: one Newton step from the warm bound where fit() takes it, else sqrt(3 ||S||^2).
  const D4 tw = f.previous, tw2 = tw * tw;
  const D4 pw = (tw2 + h.c2) * tw2 + h.c1 * tw + h.c0;
  const D4 dpw = 4.0 * tw2 * tw + 2.0 * h.c2 * tw + h.c1;
  const L4 warm = (tw > 0) & (tw2 > 0.34 * f.norm2) & (tw2 < 3.0 * f.norm2) & (dpw > 0);
  const bool all_warm = (warm[0] & warm[1] & warm[2] & warm[3]) != 0;  // the common case
  const D4 wstep = pw / dpw;
  f.l = all_warm ? tw - wstep : (warm ? tw - wstep : sqrt4(3.0 * f.norm2));
  f.converged = warm & ~f.fail & (abs4(wstep) <= 1e-8 * f.l);
  f.active = ~f.fail & ~f.converged;
}

// Whether a lane of fits f[0 .. count) is still iterating.
template <int count>
DEFORM_ALWAYS_INLINE bool any_active(const Fit4* f) {
  L4 a = f[0].active;
  for (int g = 1; g < count; ++g) a |= f[g].active;
  return any4(a);
}

// Newton's iterations on the quartics of fits f[0 .. count), until every lane has converged.
// (No lambdas here: they would not be compiled for the caller's target.)
template <int count>
DEFORM_ALWAYS_INLINE void fit4_newton(Fit4* f) {
  for (int it = 0; it < 60 && any_active<count>(f); ++it) {
    for (int g = 0; g < count; ++g) {
      const HornQuartic<D4>& h = f[g].h;
      const D4 l = f[g].l, l2 = l * l;
      const D4 p = (l2 + h.c2) * l2 + h.c1 * l + h.c0;
      const D4 dp = 4.0 * l2 * l + 2.0 * h.c2 * l + h.c1;
      L4 active = f[g].active & (dp > 0);  // a (near) double root at the top: scalar path
      const D4 step = p / dp;
      f[g].l = active ? l - step : l;
      const L4 done = active & (abs4(step) <= 1e-8 * f[g].l);
      f[g].converged |= done;
      f[g].active = active & ~done;
    }
  }
}

DEFORM_ALWAYS_INLINE void fit4_finish(const D4* s, Fit4& f, double* R, double* t) {
  const HornQuartic<D4>& h = f.h;
  const D4 l = f.l;
  L4 fail = f.fail | ~f.converged | ~(l > 0);
  const auto j = symmetric_adjugate(h.n00 - l, h.n01, h.n02, h.n03, h.n11 - l, h.n12, h.n13,
                                    h.n22 - l, h.n23, h.n33 - l);
  D4 best = abs4(j.a00);
  const L4 k1 = abs4(j.a11) > best;
  best = k1 ? abs4(j.a11) : best;
  const L4 k2 = abs4(j.a22) > best;
  best = k2 ? abs4(j.a22) : best;
  const L4 k3 = abs4(j.a33) > best;
  best = k3 ? abs4(j.a33) : best;
  fail |= ~(best > kMinRelativeCofactor * l * l * l);
  // The chosen adjugate column per lane (as fit()'s switch).
  const D4 q0 = k3 ? j.a03 : (k2 ? j.a02 : (k1 ? j.a01 : j.a00));
  const D4 q1 = k3 ? j.a13 : (k2 ? j.a12 : (k1 ? j.a11 : j.a01));
  const D4 q2 = k3 ? j.a23 : (k2 ? j.a22 : (k1 ? j.a12 : j.a02));
  const D4 q3 = k3 ? j.a33 : (k2 ? j.a23 : (k1 ? j.a13 : j.a03));

  D4 Q[9];
  quaternion_rotation(q0, q1, q2, q3, Q);
  const D4 fitted = dot9(Q, s);
  // refit(): keep the previous rotation only when it is better beyond rounding (as there).
  const L4 keep = better_beyond_rounding(f.previous, fitted, f.norm2);
  // Kept and failed lanes write their previous rotation back (the scalar refit of a failed lane
  // starts from it); the rest their fit. Rows go back by two 4x4 transposes.
  const L4 old = keep | fail;
  for (int k = 0; k < 9; ++k) Q[k] = old ? f.r[k] : Q[k];
  D4 lo[4], hi[4];
  transpose4(Q, lo);
  transpose4(Q + 4, hi);
  for (int c = 0; c < 4; ++c) {
    store4(R + 9 * c, lo[c]);
    store4(R + 9 * c + 4, hi[c]);
    R[9 * c + 8] = Q[8][c];
  }
  store4(t, keep ? f.previous : fitted);
  if (any4(fail)) {
    for (int lane = 0; lane < 4; ++lane) {
      if (!fail[lane]) continue;
      double S[9];
      for (int k = 0; k < 9; ++k) S[k] = s[k][lane];
      t[lane] = refit(S, R + 9 * lane);
    }
  }
}

/// refit() of the four rotations R[9 l .. 9 l + 9) (row-major) against the matrices whose entry
/// k is s[k][l], l = 0..3; t[l] = the objective tr(R^T S) of the returned rotation. Same results
/// as four refit() calls up to rounding.
DEFORM_ALWAYS_INLINE void refit4(const D4* s, double* R, double* t) {
  Fit4 f;
  fit4_start(s, R, f);
  fit4_newton<1>(&f);
  fit4_finish(s, f, R, t);
}

/// refit4() of four row-major matrices S[9 l .. 9 l + 9).
DEFORM_ALWAYS_INLINE void refit4(const double* S, double* R, double* t) {
  D4 s[9];
  for (int k = 0; k < 9; ++k) {
    for (int l = 0; l < 4; ++l) s[k][l] = S[9 * l + k];
  }
  refit4(s, R, t);
}

}  // namespace deform::rotation_detail
