// Components without a constrained vertex ("free components": an eye, a belt, a ball held in a
// hand) for the vertex-handle methods, whose systems are singular on such a piece. The Model
// made here wraps a method's Model; what happens to a free piece is a choice:
//   Follow (default): the piece moves rigidly with the surface nearest to it. Its anchors are
//     the kFreeComponentAnchors vertices of constrained components closest to it at rest; after
//     each solve the piece gets the best-fit rigid motion (fit_rotation of the anchors'
//     covariance about their centroids) that takes the anchors from rest to their solved
//     positions. The piece does not act back on the rest of the mesh.
//   Rest: the piece stays at its rest position (CGAL's Surface_mesh_deformation behaviour).
//   Refuse: factorize() fails with FailedPrecondition naming the free pieces.
// Follow and Rest factorize the inner method with every vertex of the free pieces constrained
// (to rest): the pieces are disconnected, so that changes nothing for the other vertices.
#pragma once

#include <memory>

#include "deform/deformer.h"
#include "mesh/components.h"

namespace deform {

enum class FreeComponents { Follow, Rest, Refuse };

/// Anchors per free component in FreeComponents::Follow (fewer when the constrained
/// components have fewer vertices).
inline constexpr int kFreeComponentAnchors = 32;

/// Wraps `inner` (ControlKind::Vertices) so that its factorize() treats free components as
/// `mode` says; every other call is the inner model's. factorize() with no free component is
/// the inner model's. Errors of factorize() beyond the inner's: FailedPrecondition for Refuse
/// (the message names each free piece's size and smallest vertex id).
/// @param[in] components  of the inner model's mesh graph (label per vertex)
/// @param[in] rest        #V x 3 rest positions
std::unique_ptr<Model> with_free_components(std::unique_ptr<Model> inner, Components components,
                                            Eigen::MatrixX3d rest, FreeComponents mode);

}  // namespace deform
