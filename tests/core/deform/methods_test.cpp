#include "deform/methods.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "mesh/primitives.h"

namespace deform {
namespace {

// The box [-h, h]^3 as a closed outward cage.
TriangleMesh box_cage(double h) {
  TriangleMesh c = cube_surface();
  c.V = (2 * h * c.V.array() - h).matrix();
  return c;
}

TEST(Methods, ListsLaplacianAndArapWithTheirOptions) {
  const auto& specs = method_specs();
  ASSERT_GE(specs.size(), 2u);
  EXPECT_EQ(specs[0].name, "laplacian");
  EXPECT_EQ(specs[1].name, "arap");
  EXPECT_FALSE(specs[0].iterative);
  EXPECT_TRUE(specs[1].iterative);
  for (const MethodSpec& m : specs) {
    EXPECT_FALSE(m.description.empty()) << m.name;
    for (const OptionSpec& o : m.options) {
      EXPECT_FALSE(o.description.empty()) << m.name << "." << o.name;
      EXPECT_TRUE(o.type == "int" || o.type == "double" || o.type == "bool" || o.type == "enum")
          << o.type;
      if (o.type == "enum") {
        EXPECT_NE(std::find(o.choices.begin(), o.choices.end(), o.default_value), o.choices.end())
            << m.name << "." << o.name;
      }
    }
    // Every default parses (a method with a cage gets a box around the test meshes).
    MethodOptions defaults;
    for (const OptionSpec& o : m.options) defaults[o.name] = o.default_value;
    const TriangleMesh cage = box_cage(3.0);
    ModelInputs inputs;
    if (m.controls == ControlKind::Cage) inputs.cage = &cage;
    if (m.surface) {
      // arap2d takes planar meshes only (arap2d.h).
      const TriangleMesh mesh = m.name == "arap2d" ? grid(3, 3) : icosphere(1);
      // The shape-to-shape inputs: the mesh itself (same connectivity, any shape would do).
      auto needs = [&m](const char* role) {
        return std::find(m.inputs.begin(), m.inputs.end(), role) != m.inputs.end();
      };
      if (needs("target")) inputs.target = &mesh;
      if (needs("source_rest")) inputs.source_rest = &mesh;
      if (needs("pose")) inputs.pose = &mesh;
      auto model = prepare_model(m.name, Mesh{mesh}, defaults, inputs);
      EXPECT_TRUE(model.is_ok()) << m.name << ": " << model.status().to_string();
    }
    if (m.volume && m.inputs.empty()) {
      auto model = prepare_model(m.name, Mesh{tet_box(2, 2, 2)}, {}, inputs);
      EXPECT_TRUE(model.is_ok()) << m.name << ": " << model.status().to_string();
    }
  }
  const auto arap = find_method("arap");
  ASSERT_TRUE(arap.is_ok());
  EXPECT_EQ((*arap)->name, "arap");
}

TEST(Methods, FreeFormMethodsTakeTheirControlStructureAndOthersRefuseIt) {
  const TriangleMesh cage = box_cage(3.0);
  ModelInputs with_cage;
  with_cage.cage = &cage;
  for (const char* name : {"mvc", "harmonic", "wachspress", "barycentric"}) {
    auto spec = find_method(name);
    ASSERT_TRUE(spec.is_ok()) << name;
    EXPECT_EQ((*spec)->controls, ControlKind::Cage);
    EXPECT_EQ((*spec)->inputs, std::vector<std::string>{"cage"});
    auto missing = prepare_model(name, Mesh{icosphere(1)}, {});
    ASSERT_FALSE(missing.is_ok()) << name;
    EXPECT_NE(missing.status().message().find("needs a cage"), std::string::npos);
    auto model = prepare_model(name, Mesh{icosphere(1)}, {}, with_cage);
    ASSERT_TRUE(model.is_ok()) << name << ": " << model.status().to_string();
    EXPECT_EQ((*model)->control_kind(), ControlKind::Cage);
    EXPECT_EQ((*model)->control_count(), 8);
  }
  auto arap = prepare_model("arap", Mesh{icosphere(1)}, {}, with_cage);
  ASSERT_FALSE(arap.is_ok());
  EXPECT_NE(arap.status().message().find("takes no cage"), std::string::npos);
  ModelInputs lattice;
  lattice.lattice = LatticeSpec{};
  lattice.lattice->degree = {2, 1, 3};
  EXPECT_FALSE(prepare_model("mvc", Mesh{icosphere(1)}, {}, lattice).is_ok());
  auto l = prepare_model("lattice", Mesh{icosphere(1)}, {}, lattice);
  ASSERT_TRUE(l.is_ok()) << l.status().to_string();
  EXPECT_EQ((*l)->control_kind(), ControlKind::Lattice);
  EXPECT_EQ((*l)->control_count(), 3 * 2 * 4);
  // Without a lattice: the default 3 x 3 x 3.
  auto d = prepare_model("lattice", Mesh{icosphere(1)}, {});
  ASSERT_TRUE(d.is_ok());
  EXPECT_EQ((*d)->control_count(), 64);
  // The vertex methods keep their own vertices as controls.
  auto a = prepare_model("arap", Mesh{icosphere(1)}, {});
  ASSERT_TRUE(a.is_ok());
  EXPECT_EQ((*a)->control_kind(), ControlKind::Vertices);
  EXPECT_EQ((*a)->control_count(), (*a)->vertex_count());
  EXPECT_EQ((*a)->control_rest(), nullptr);
}

TEST(Methods, ListsLseAsADirectSurfaceMethodWithWeightsAndSolverOptions) {
  const auto lse = find_method("lse");
  ASSERT_TRUE(lse.is_ok()) << lse.status().to_string();
  const MethodSpec& m = **lse;
  EXPECT_FALSE(m.iterative);
  EXPECT_TRUE(m.surface);
  EXPECT_FALSE(m.volume);
  std::vector<std::string> names;
  for (const OptionSpec& o : m.options) names.push_back(o.name);
  EXPECT_EQ(names, (std::vector<std::string>{"weights", "solver", "ordering", "threads",
                                             "free_components"}));
  EXPECT_EQ(m.options[0].default_value, "cotan");
  EXPECT_EQ(m.options[0].choices, (std::vector<std::string>{"cotan", "uniform"}));
  auto model = prepare_model("lse", Mesh{icosphere(2)}, {{"weights", "uniform"}});
  ASSERT_TRUE(model.is_ok()) << model.status().to_string();
  EXPECT_EQ((*model)->method(), "lse");
  EXPECT_NE(find_method("nope").status().message().find("lse"), std::string::npos);
  // A direct method: no iteration options.
  const auto s = prepare_model("lse", Mesh{icosphere(1)}, {{"iterations", "3"}}).status();
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find("'iterations'"), std::string::npos) << s.message();
}

TEST(Methods, UnknownMethodIsNotFoundAndListsTheKnownOnes) {
  const auto m = find_method("fem");
  EXPECT_EQ(m.status().code(), ErrorCode::NotFound);
  EXPECT_NE(m.status().message().find("arap"), std::string::npos) << m.status().message();
  EXPECT_EQ(prepare_model("fem", Mesh{icosphere(0)}, {}).status().code(), ErrorCode::NotFound);
}

TEST(Methods, OptionErrorsNameTheKeyAndTheValue) {
  const Mesh mesh{icosphere(1)};
  auto s = prepare_model("arap", mesh, {{"iteratons", "5"}}).status();
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find("'iteratons'"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("iterations"), std::string::npos) << s.message();  // lists valid keys
  struct Case {
    const char* method;
    const char* key;
    const char* value;
  };
  const Case cases[] = {
      {"arap", "iterations", "abc"},    {"arap", "iterations", "0"},
      {"arap", "iterations", "2.5"},    {"arap", "tolerance", "-1"},
      {"arap", "tolerance", "nan"},     {"arap", "energy", "smooth"},
      {"arap", "solver", "lu"},         {"laplacian", "soft_weight", "0"},
      {"laplacian", "weights", "mean"}, {"laplacian", "constraints", "maybe"},
      {"arap", "ordering", "colamd"},   {"lse", "weights", "mean"},
      {"lse", "solver", "lu"},          {"lse", "threads", "-1"},
  };
  for (const Case& c : cases) {
    s = prepare_model(c.method, mesh, {{c.key, c.value}}).status();
    EXPECT_EQ(s.code(), ErrorCode::InvalidArgument) << c.key << "=" << c.value;
    EXPECT_NE(s.message().find(c.key), std::string::npos) << s.message();
    EXPECT_NE(s.message().find(c.value), std::string::npos) << s.message();
  }
  s = prepare_model("arap", mesh, {{"solver", "eigen"}, {"ordering", "metis"}}).status();
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
}

TEST(Methods, ArapOnTetMeshesUsesElements) {
  const Mesh tets{tet_box(2, 2, 2)};
  EXPECT_TRUE(prepare_model("arap", tets, {}).is_ok());
  EXPECT_TRUE(prepare_model("arap", tets, {{"energy", "elements"}}).is_ok());
  const auto s = prepare_model("arap", tets, {{"energy", "spokes_and_rims"}}).status();
  EXPECT_EQ(s.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(s.message().find("elements"), std::string::npos) << s.message();
  EXPECT_TRUE(prepare_model("arap", Mesh{icosphere(1)}, {{"energy", "elements"}}).is_ok());
}

// A shape-to-shape input is refused by the methods that do not take it, and missing ones are
// named by the methods that need them.
TEST(Methods, ShapeInputsAreNeededByTheirMethodsAndRefusedByOthers) {
  const TriangleMesh mesh = icosphere(1);
  ModelInputs pose;
  pose.pose = &mesh;
  const Status refused = prepare_model("arap", Mesh{mesh}, {}, pose).status();
  EXPECT_EQ(refused.code(), ErrorCode::InvalidArgument);
  EXPECT_NE(refused.message().find("takes no auxiliary input 'pose'"), std::string::npos)
      << refused.message();
  for (const char* method : {"interpolate", "register", "transfer"}) {
    const Status missing = prepare_model(method, Mesh{mesh}, {}, {}).status();
    EXPECT_EQ(missing.code(), ErrorCode::InvalidArgument) << method;
    EXPECT_NE(missing.message().find("needs the auxiliary input"), std::string::npos)
        << missing.message();
  }
  EXPECT_TRUE(prepare_model("interpolate", Mesh{mesh}, {}, pose).is_ok());
}

TEST(Methods, SurfaceMethodsRefuseTetMeshes) {
  const Mesh tets{tet_box(1, 1, 1)};
  for (const MethodSpec& m : method_specs()) {
    if (m.volume) continue;
    const auto s = prepare_model(m.name, tets, {}).status();
    EXPECT_EQ(s.code(), ErrorCode::InvalidArgument) << m.name;
    EXPECT_NE(s.message().find("tetrahedral"), std::string::npos) << s.message();
  }
}

}  // namespace
}  // namespace deform
