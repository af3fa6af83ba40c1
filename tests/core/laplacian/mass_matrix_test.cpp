#include "laplacian/mass_matrix.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <vector>

#include "core/laplacian/laplacian_test_util.h"
#include "mesh/primitives.h"
#include "support/test_meshes.h"

namespace deform {
namespace {

using testing::good_meshes;
using testing::interior;

TEST(MassMatrix, SumsToTheAreaAndMatchesLibiglOnTheCube) {
  for (const auto* a : good_meshes()) {
    double area = 0;
    for (int f = 0; f < a->mesh.face_count(); ++f) {
      const Eigen::Vector3d p = a->mesh.V.row(a->mesh.F(f, 0)), q = a->mesh.V.row(a->mesh.F(f, 1)),
                            r = a->mesh.V.row(a->mesh.F(f, 2));
      area += 0.5 * (q - p).cross(r - p).norm();
    }
    for (MassMatrixType t : {MassMatrixType::Barycentric, MassMatrixType::Voronoi}) {
      const auto M = mass_matrix(a->mesh, t);
      ASSERT_TRUE(M.is_ok()) << a->name;
      EXPECT_NEAR(M->sum(), area, 1e-12 * area) << a->name;
      EXPECT_GE(M->minCoeff(), 0) << a->name;
    }
  }
  // libigl: cube barycentric entries = (#adjacent triangles) * 0.5 / 3.
  const TriangleMesh c = cube_surface();
  const auto M = mass_matrix(c, MassMatrixType::Barycentric);
  ASSERT_TRUE(M.is_ok());
  std::vector<int> count(8, 0);
  for (int f = 0; f < c.face_count(); ++f)
    for (int k = 0; k < 3; ++k) ++count[c.F(f, k)];
  for (int v = 0; v < 8; ++v) EXPECT_NEAR((*M)[v], count[v] * 0.5 / 3.0, 1e-15);
  // A regular grid is non-obtuse: Voronoi cells of interior vertices are exactly h^2.
  const TriangleMesh g = grid(4, 4);
  const auto MV = mass_matrix(g, MassMatrixType::Voronoi);
  ASSERT_TRUE(MV.is_ok());
  for (int v : interior(g)) EXPECT_NEAR((*MV)[v], 1.0 / 16.0, 1e-15);
}

}  // namespace
}  // namespace deform
