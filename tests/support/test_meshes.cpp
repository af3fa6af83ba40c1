#include "support/test_meshes.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "mesh/primitives.h"

namespace deform::testing {

TriangleMesh jittered_grid(int n, double jitter, unsigned seed) {
  TriangleMesh m = grid(n, n, 1.0, 1.0);
  std::mt19937 rng{seed};
  std::uniform_real_distribution<double> u(-jitter / n, jitter / n);
  for (int j = 1; j < n; ++j) {
    for (int i = 1; i < n; ++i) {
      const int v = j * (n + 1) + i;
      m.V(v, 0) += u(rng);
      m.V(v, 1) += u(rng);
    }
  }
  return m;
}

TetMesh random_tet(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  TetMesh m;
  m.V.resize(4, 3);
  for (int k = 0; k < 12; ++k) m.V(k / 3, k % 3) = u(rng);
  m.T.resize(1, 4);
  m.T << 0, 1, 2, 3;
  return m;
}

const std::vector<NamedMesh>& mesh_assets() {
  static const std::vector<NamedMesh> assets = [] {
    std::vector<NamedMesh> a;
    a.push_back({"tetrahedron", tetrahedron_surface(), true, true, false});
    a.push_back({"cube", cube_surface(), true, true, false});
    a.push_back({"icosphere2", icosphere(2), true, true, false});
    a.push_back({"grid8_jittered", jittered_grid(8, 0.35, 0), false, true, false});
    a.push_back({"cylinder", cylinder(12, 6, 0.3, 2.0), true, true, false});
    a.push_back({"torus", torus(16, 8, 1.0, 0.3), true, true, false});
    {
      // Two triangles fans sharing one vertex only (a "bowtie"): vertex 0 is non-manifold.
      TriangleMesh m;
      m.V.resize(5, 3);
      m.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
      m.F.resize(2, 3);
      m.F << 0, 1, 2, 0, 3, 4;
      a.push_back({"bowtie", m, false, false, false});
    }
    {
      TriangleMesh m = grid(2, 1);
      // Move vertex 4 onto vertex 1: triangles (0,1,4) and (1,5,4) get zero area.
      m.V.row(4) = m.V.row(1);
      a.push_back({"degenerate", m, false, true, true});
    }
    return a;
  }();
  return assets;
}

const NamedMesh* find_asset(const std::string& name) {
  for (const auto& m : mesh_assets())
    if (m.name == name) return &m;
  return nullptr;
}

std::vector<const NamedMesh*> closed_meshes() {
  std::vector<const NamedMesh*> out;
  for (const auto& m : mesh_assets())
    if (m.closed && m.manifold && !m.degenerate) out.push_back(&m);
  return out;
}

std::vector<const NamedMesh*> boundary_meshes() {
  std::vector<const NamedMesh*> out;
  for (const auto& m : mesh_assets())
    if (!m.closed && m.manifold && !m.degenerate) out.push_back(&m);
  return out;
}

std::vector<const NamedMesh*> good_meshes() {
  std::vector<const NamedMesh*> out;
  for (const auto& m : mesh_assets())
    if (m.manifold && !m.degenerate) out.push_back(&m);
  return out;
}

std::string shared_path(const std::string& relative) {
  const char* env = std::getenv("DEFORM_SHARED_DIR");
  const std::filesystem::path root = env && *env ? env : DEFORM_SHARED_DIR;
  const std::filesystem::path p = root / relative;
  std::error_code ec;
  return std::filesystem::exists(p, ec) ? p.string() : std::string();
}

std::vector<std::string> present_shared(const std::vector<std::string>& relative) {
  std::vector<std::string> present;
  std::string missing;
  for (const std::string& rel : relative) {
    if (!shared_path(rel).empty()) {
      present.push_back(rel);
    } else {
      missing += (missing.empty() ? "" : " ") + rel;
    }
  }
  if (!missing.empty()) {
    ::testing::Test::RecordProperty("missing_shared", missing);
    std::cout << "[ MISSING  ] shared data not available (not checked): " << missing << std::endl;
  }
  return present;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace deform::testing
