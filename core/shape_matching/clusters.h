// Overlapping regions of a point set for shape matching's cluster mode (Müller et al. 2005,
// section 4.4: "we divide the set of particles into overlapping clusters"): large or articulated
// bodies get one goal per region instead of one for the whole body, so that regions can rotate
// relative to each other and the body bends where regions overlap.
//
// Construction (deterministic, on the rest positions):
//  1. `count` seeds by farthest-point sampling, starting from the point farthest from the
//     mass-weighted centroid (ties: the lowest id);
//  2. 8 rounds of Lloyd's k-means (assign each point to its nearest centre, ties to the lower
//     cluster; move each centre to its cluster's mass-weighted centroid); clusters that end up
//     empty are dropped, so fewer than `count` regions can result (never more);
//  3. overlap: point i joins every cluster c whose centre z_c satisfies
//     |p_i - z_c| <= (1 + overlap) d_i + overlap * r, with d_i its distance to its nearest
//     centre and r the mean distance of the points to their nearest centres, so a band around
//     each bisector (wider for a larger `overlap`) lies in both neighbours. overlap = 0 gives a
//     partition (the regions then move independently: a body falls apart).
// Every point is in at least one cluster (its nearest).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/status.h"

namespace deform {

/// Overlapping clusters of the points P (#P x 3) with masses m (#P, > 0).
/// @param[in] count    clusters wanted, >= 1 (1: one cluster of every point)
/// @param[in] overlap  >= 0 (above)
/// @return each cluster's point ids, sorted ascending; clusters ordered by their smallest id.
/// Errors: InvalidArgument for count < 1, overlap < 0 or not finite, a size mismatch of m, or
/// non-finite positions (naming the point).
Result<std::vector<std::vector<int>>> overlapping_clusters(const Eigen::MatrixX3d& P,
                                                           const Eigen::VectorXd& m, int count,
                                                           double overlap);

}  // namespace deform
