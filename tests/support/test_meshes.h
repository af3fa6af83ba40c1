// Shared test assets: small meshes generated in code (built once), and access to the real
// meshes and scenarios in ../shared/ for the slower tests (which skip when it is absent).
#pragma once

#include <random>
#include <string>
#include <vector>

#include "mesh/mesh.h"

namespace deform::testing {

struct NamedMesh {
  std::string name;
  TriangleMesh mesh;
  bool closed = false;      ///< no boundary edges
  bool manifold = true;     ///< edge- and vertex-manifold
  bool degenerate = false;  ///< has zero-area triangles
};

/// Generated meshes: tetrahedron, cube, icosphere(2), open grid (jittered), cylinder, torus,
/// a non-manifold "bowtie" (two triangles sharing only a vertex), and one with a
/// degenerate triangle. Built once per process.
const std::vector<NamedMesh>& mesh_assets();
/// The asset called `name`, or null.
const NamedMesh* find_asset(const std::string& name);
/// The closed, manifold, non-degenerate subset.
std::vector<const NamedMesh*> closed_meshes();
/// Manifold, non-degenerate meshes with a boundary.
std::vector<const NamedMesh*> boundary_meshes();
/// Every manifold non-degenerate mesh.
std::vector<const NamedMesh*> good_meshes();

/// A planar grid whose interior vertices are moved randomly (seeded) by up to `jitter` of a
/// cell, producing obtuse triangles and negative cotangent weights.
TriangleMesh jittered_grid(int n, double jitter, unsigned seed);

/// One tetrahedron whose 4 corners are drawn uniformly from [-1, 1]^3 (either orientation,
/// slivers included): V is 4 x 3 (corner k from draws 3k..3k+2), T = (0 1 2 3), F empty.
TetMesh random_tet(std::mt19937& rng);

/// Absolute path of a file under ../shared (e.g. "meshes/knight.off"), or "" when the shared
/// folder is absent.
std::string shared_path(const std::string& relative);
/// The paths among `relative` that exist under ../shared, in their order. Each missing one is
/// printed and recorded in the test's "missing_shared" property, so that a test looping over
/// several files shows which it did not check; a test skips (GTEST_SKIP) when none is present.
std::vector<std::string> present_shared(const std::vector<std::string>& relative);
/// Reads a whole file into a string; throws std::runtime_error if it cannot.
std::string read_file(const std::string& path);

}  // namespace deform::testing

/// Skips the current test when ../shared is not available.
#define DEFORM_REQUIRE_SHARED(rel)                            \
  do {                                                        \
    if (::deform::testing::shared_path(rel).empty())          \
      GTEST_SKIP() << "shared data not available: " << (rel); \
  } while (0)
