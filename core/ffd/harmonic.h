// Harmonic coordinates (Joshi, Meyer, DeRose, Green & Sanocki 2007, "Harmonic coordinates for
// character articulation"): for each cage vertex j, the solution h_j of Laplace's equation in the
// cage's interior whose boundary values are the piecewise-linear hat function of j on the cage
// (barycentric on each cage triangle; linear on each polygon edge in 2-D). Discretized on a
// regular grid; one sparse Cholesky factorization (METIS order) shared by every cage vertex,
// three right-hand sides per solve; a point's coordinates are the trilinear (bilinear)
// interpolation of the node values of its cell.
//
// The grid: cubic (square) cells of h = (longest side of the cage's box) / resolution; along
// each axis c = ceil(extent / h) cells (at least one) plus one on either side, centred on the
// box, so c + 3 nodes from origin = centre - (c + 2) h / 2; node (i, j, k) is numbered
// i + n0 (j + n1 k). A planar cage's grid is in x, y only (one layer at the cage's z).
// Interior nodes are those inside the cage (inside_cage: winding numbers at the nodes of cells
// the cage may touch, spread to the other nodes through grid edges, which cannot cross it).
//
// Boundary treatment, refined from the paper's (Dirichlet nodes just outside the cage valued at
// their closest cage points, which shifts the boundary by up to a cell): the 7-point (2-D:
// 5-point) stencil of an interior node uses, on each grid edge that the cage crosses (towards an
// outside neighbour, or towards an inside one across a gap narrower than a cell, as at a
// notch's tip), the crossing itself at its exact distance t h along the edge, valued by the hat
// functions there, with weight 1 / t (the symmetric Shortley-Weller form of Gibou et al. 2002:
// exact for linear functions, and still a symmetric M-matrix). Interior nodes within 1e-6 h of
// the cage are fixed to the hat functions at their closest cage points. Corners of a point's
// cell that are outside the cage take the hat functions at their closest cage points (the
// paper's Dirichlet values). Measured against the paper's treatment (every stencil edge to an
// outside node valued at that node's closest cage point): the armadillo in its box cage at
// resolutions 16, 32, 48, 64 had linear precision errors of 0.026, 0.015, 0.010, 0.0079 of the
// diagonal (3e-14 at most here), the octahedron at 8, 16, 32 0.039, 0.020, 0.0097 (0.012,
// 0.006, 0.003 here), for about the same cost.
//
// Properties: non-negative and a partition of unity to rounding (the discrete maximum
// principle: non-negative boundary values that sum to one). Linear precision is exact to
// rounding at every point whose cell has no corner outside the cage: every point deeper inside
// than a cell's diagonal, and all of them where the cage's faces lie on grid planes or the mesh
// keeps a cell away from the cage (the armadillo in its box cage at resolutions 16-64: 2e-15 to
// 3e-14 of the diagonal). In cells the cage cuts it is first order in h, bounded by the outside
// corners' weights times their distances to the cage: about 0.1 / resolution of the diagonal on
// an octahedron or a concave polygon (0.012, 0.006, 0.003 at 8, 16, 32). At reflex cage edges
// and vertices the coordinates themselves have singular gradients (1 - h_j ~ r^(pi / angle)),
// so interpolation there converges more slowly. Features of the cage thinner than a cell hold
// no node and are only interpolated from the closest-point values around them.
//
// Cost (armadillo, 43k points, 98-vertex box cage, 2 threads; factor_bytes / total): resolution
// 16: 1.1 MB / 0.5 s; 32: 25 MB / 1.2 s; 48: 145 MB / 3.7 s; 64: 487 MB / 13 s. The factor
// grows about 20-fold per doubling of the resolution (nested dissection of a 3-D grid), so
// resolutions past ~80 need gigabytes; the 2^24-node limit bounds the grid, not the factor.
#pragma once

#include <Eigen/Core>

#include "common/status.h"
#include "ffd/controls.h"
#include "ffd/coordinates.h"

namespace deform {

struct HarmonicOptions {
  int resolution = 32;  ///< grid cells along the longest side of the cage's box, 4 to 256
  int threads = 0;      ///< 0 = all hardware threads
};

/// W: #points x #cage vertices. Figures: linear_precision_error (max |W C - p| over the points /
/// the cage's bounding-box diagonal), partition_of_unity_error, grid_nodes, interior_nodes,
/// unknowns (interior nodes not fixed on the cage), fixed_nodes (valued at their closest cage
/// points), boundary_links (stencil terms reaching the cage or a fixed node),
/// crossing_fallbacks (cut edges whose crossing rounding hid: valued as in the paper; 0 in
/// every test), factor_bytes, resolution, grid_ms, factorize_ms, solve_ms. Errors:
/// InvalidArgument when the resolution is out of range or a point lies outside the cage
/// (check_encloses); ResourceExhausted when the grid would exceed 2^24 nodes or memory runs
/// out; NumericalFailure if the factorization fails.
Result<Coordinates> harmonic_coordinates(const Cage& cage, const Eigen::MatrixX3d& points,
                                         const HarmonicOptions& options);

}  // namespace deform
