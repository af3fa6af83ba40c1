// The per-face and per-vertex loops of the spokes-and-rims ARAP iteration (arap.cpp), compiled
// for the baseline and for AVX2 + FMA and dispatched by kernel_isa() (common/kernel_isa.h).
//
// Both steps go through a per-face scratch of kFaceStride doubles, so that what a face
// contributes is computed once instead of once per corner (three times):
//   local step   face_covariances: C_f = (x1 - x0) v1^T + (x2 - x0) v2^T (as C_f^T row-major,
//                9) and ||C_f||^2 / area (1); vertex_rotations: S_i^T = sum of C_f^T over the
//                faces around i, the warm-started rotation fit (of S_i^T: R_i^T), and the
//                vertex's energy term.
//   rhs          face_rotated_corners: (R_a + R_b + R_c) v_c for the three corners c (3 x 3);
//                vertex_rhs: b_i = 1/3 sum of that over the corners of i.
// Transposed storage keeps the columns of C_f and of R_i contiguous, so that the face passes
// work on rows of three as vectors of four; they read one double past a vertex's x (3) and R
// (9): both arrays carry one padding entry. Accesses to the face scratch stay inside the face's
// ten doubles (the per-vertex sums read them as two vectors and a pair): with the passes run
// block by block on several threads, the next face may be another thread's.
// Ids are internal (arap.cpp); Fx, corner and inv_area are SurfaceData's tables. The index
// tables hold offsets rather than ids (the kernels' loops then spend no instructions decoding
// them): Fx[3 f + k] = 3 * (vertex k of face f), the offset of its row in x (and a third of the
// offset of its rotation in R); per incidence p (the faces around vertex i are
// inc_ptr[i] .. inc_ptr[i + 1]), inc_face[p] = kFaceStride * f, the offset of the face's
// scratch, and inc_corner[p] = inc_face[p] + 3 * corner, the offset of the vertex's row in it.
#pragma once

namespace deform::arap_kernels {

constexpr int kFaceStride = 10;

/// The largest face count whose scratch offsets (inc_corner) fit an int.
constexpr long long kMaxFaces = (2147483647LL - 6) / kFaceStride;

struct FaceTables {
  const int* Fx = nullptr;
  const double* corner = nullptr;
  const double* inv_area = nullptr;
  const int* inc_ptr = nullptr;
  const int* inc_face = nullptr;
  const int* inc_corner = nullptr;
  const double* rest = nullptr;  // per vertex: the rest part of its energy
};

/// Faces [begin, end): writes out[kFaceStride f ..].
void face_covariances(const FaceTables& t, const double* x, int begin, int end, double* out);

/// Vertices [begin, end): fits R^T (9 per vertex, warm: R holds the previous ones) to the sums
/// of the faces' covariances in `face`; returns the sum of the vertices' energy terms.
double vertex_rotations(const FaceTables& t, const double* face, int begin, int end, double* R);

/// Faces [begin, end): writes out[kFaceStride f .. + 10) (the last entry is junk).
void face_rotated_corners(const FaceTables& t, const double* R, int begin, int end, double* out);

/// Right-hand side rows [begin, end) of the unconstrained vertices uv: B0[r], B1[r], B2[r].
void vertex_rhs(const FaceTables& t, const double* face, const int* uv, int begin, int end,
                double* B0, double* B1, double* B2);

}  // namespace deform::arap_kernels
