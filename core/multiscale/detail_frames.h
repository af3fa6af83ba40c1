// Details of a surface P over a base surface B of the same connectivity, encoded per vertex in
// the base's local frame so that they rotate with the base: the decomposition's detail part and
// the reconstruction operator of multi-scale editing (Kobbelt et al. 1998, "Interactive
// multi-resolution modeling on arbitrary meshes"; Botsch & Sorkine 2008, "On linear variational
// surface deformation methods", section 6).
//
// The frame of vertex i on a surface with positions Y (the base at rest, or the edited base):
//   n_i  the area-weighted normal: sum over the faces f around i of (y_j - y_i) x (y_k - y_i)
//        (twice the face's area times its unit normal, for f = (i, j, k) in its own order),
//        normalized;
//   t_i  the edge to i's reference neighbour r_i, y_(r_i) - y_i, projected on the plane
//        orthogonal to n_i, normalized; r_i is fixed at rest: the neighbour whose projected edge
//        is longest relative to its length (the one closest to the tangent plane);
//   s_i  n_i x t_i.
// The detail of vertex i is d_i = [t_i s_i n_i]^T (p_i - b_i) (its rest frame on B), and a
// deformed base B' gives x_i = b'_i + [t'_i s'_i n'_i] d_i. A rigid motion of B (y -> R y + c)
// rotates every frame by R, so x = R p + c up to rounding; translations leave frames unchanged.
//
// Degenerate frames, where no rotation can be read off the base:
//   at rest: a vertex in no face, a vanishing normal (|sum of the crosses| <= kDegenerateFrame
//   times the sum of |e_j||e_k| over the faces: a flat fold, weightless faces only) or every
//   projected edge shorter than kDegenerateTangent of its edge: the detail is kept as the global
//   offset p_i - b_i (it translates with the base, it does not rotate);
//   when decoding: the same tests on B'; such a vertex gets b'_i plus its rest offset p_i - b_i
//   (its frame taken as the rest one) for this solve.
// A vertex with p_i == b_i (held in the decomposition) decodes to b'_i exactly.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "common/status.h"

namespace deform {

class WorkerPool;

/// Below this ratio |sum of crosses| / sum |e_j||e_k| a vertex's normal is degenerate.
inline constexpr double kDegenerateFrame = 1e-10;
/// Below this ratio |projected edge| / |edge| a reference edge gives no tangent.
inline constexpr double kDegenerateTangent = 1e-6;

/// The details of P over B and what decoding needs. Immutable once made.
struct DetailEncoding {
  int vertex_count = 0;
  /// Faces around each vertex: faces[face_start[i] .. face_start[i+1]); for each such entry p
  /// the face's other two corners in its own cyclic order from i: ring[2p], ring[2p+1].
  std::vector<int> face_start, faces, ring;
  Eigen::MatrixX3i F;  ///< #F x 3, the triangles
  /// Per vertex: its reference neighbour, or -1 when the detail is a global offset (degenerate
  /// rest frame) or zero.
  std::vector<int> reference;
  Eigen::MatrixX3d local;      ///< #V x 3: d_i = (t, s, n) coordinates of p_i - b_i (0 where -1)
  Eigen::MatrixX3d offset;     ///< #V x 3: p_i - b_i in global coordinates
  int degenerate_at_rest = 0;  ///< vertices with a nonzero offset and no rest frame

  std::size_t memory_bytes() const;
};

/// Encodes the details of P over B.
/// @param[in] P  #V x 3 the surface (rest positions)
/// @param[in] B  #V x 3 the base surface
/// @param[in] F  #F x 3 triangles, ids in [0, #V)
/// Errors: InvalidArgument for shapes that differ, ids out of range or non-finite positions.
Result<DetailEncoding> encode_details(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& B,
                                      const Eigen::MatrixX3i& F);

/// Reconstruction: x_i = b'_i + [t'_i s'_i n'_i] d_i for every vertex, frames read off Bd.
/// @param[in]  Bd    #V x 3 the deformed base
/// @param[out] X     #V x 3 (resized when its shape differs)
/// @param[in]  pool  optional; the result does not depend on it
/// @return the number of vertices whose deformed frame was degenerate (decoded with the rest
///         frame). Linear time; allocates nothing when X has its shape.
/// @pre Bd has enc.vertex_count rows and finite entries.
int decode_details(const DetailEncoding& enc, const Eigen::MatrixX3d& Bd, Eigen::MatrixX3d& X,
                   WorkerPool* pool = nullptr);

}  // namespace deform
