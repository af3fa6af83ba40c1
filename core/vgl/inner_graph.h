// The volumetric graph of Zhou et al. 2005 ("Large mesh deformation using the volumetric graph
// Laplacian", SIGGRAPH, section 3.1): the surface's vertices and edges plus points inside the
// closed surface, so that a Laplacian energy on the graph resists the volume loss and the local
// self-intersections that a surface-only energy allows on large bends.
//
// Construction, with h = spacing (absolute units):
//  - inner shell: the surface vertices are clustered by the cells of an axis-aligned grid of
//    cell h; each cluster's centroid, moved inward by offset * h along the cluster's
//    area-weighted normal, is a shell point when it lies inside the surface, joined to the 3
//    vertices of the cluster nearest to the centroid (the paper offsets every vertex and joins
//    it to its offset; one point per cluster keeps the graph to a few thousand inner points at
//    any surface resolution, and few links per shell point keep the factorization's fill near
//    that of the surface alone).
//  - lattice: the nodes of a regular grid of spacing h inside the surface, each joined to its
//    (up to 6) axis neighbours inside; a shell point is joined to the lattice nodes and to the
//    shell points within 1.5 h of it.
//  - an inner edge is kept only when its midpoint lies inside the surface too (an edge between
//    two inside points across a gap outside, such as between the legs, is left out), as the
//    paper leaves out edges that leave the volume.
//  - inner points whose neighbours do not span a plane (no rotation fit, see vgl.h) are removed,
//    repeatedly, and so are inner points not connected to the surface through the graph.
// Inside means a nonzero winding number along a ray in +x (signed crossings of the surface's
// triangles, found through a 2-D bin grid over y and z): exact for a closed surface whatever
// its orientation or nesting of components. The lattice is offset from the bounding box by an
// irrational fraction of h so that no ray meets an edge of the triangulation exactly.
//
// A surface with boundary edges is refused: the inside of an open surface is not defined.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/status.h"
#include "laplacian/adjacency.h"
#include "mesh/mesh.h"

namespace deform {

enum class GraphEdgeWeights {
  Uniform,          ///< every graph edge weighs 1
  InverseDistance,  ///< w_ij = h / |p_i - p_j| (shorter edges weigh more; unitless)
};

struct InnerGraphOptions {
  double spacing = 0;   ///< h, > 0, absolute units (vgl.h derives it from the diagonal)
  double offset = 0.5;  ///< the inner shell's inward offset, in units of h, in (0, 2]
  GraphEdgeWeights weights = GraphEdgeWeights::Uniform;
};

/// The graph: points 0 .. #surface-1 are the surface's vertices (same ids), then the shell
/// points, then the lattice points.
struct VolumetricGraph {
  Eigen::MatrixX3d P;         ///< #N x 3 rest positions of every graph point
  int surface = 0;            ///< #V: surface vertices
  int shell = 0;              ///< inner shell points
  int lattice = 0;            ///< lattice points
  VertexAdjacency adjacency;  ///< surface edges and inner edges, symmetric
  std::vector<double> w;      ///< per adjacency entry, symmetric
  int inner_edges() const;    ///< edges with an inner endpoint
};

/// The boundary loops of a triangle mesh (connected components of the edges used by one face),
/// each as its vertex count and smallest vertex id; empty for a closed mesh.
struct BoundaryLoop {
  int vertices = 0;
  int first = 0;
};
std::vector<BoundaryLoop> boundary_loops(const TriangleMesh& mesh);

/// Builds the graph of a closed triangle mesh.
/// Errors: InvalidArgument when the mesh has boundary loops (the message names each loop's size
/// and smallest vertex, and says that vgl needs a closed surface), or for options out of range.
/// @pre the mesh's ids are in range and its positions finite (check_triangles).
Result<VolumetricGraph> volumetric_graph(const TriangleMesh& mesh,
                                         const InnerGraphOptions& options);

/// Whether each point lies inside the closed surface (nonzero winding number, see above).
/// @pre the mesh is closed
std::vector<char> inside_closed_surface(const TriangleMesh& mesh, const Eigen::MatrixX3d& points);

}  // namespace deform
