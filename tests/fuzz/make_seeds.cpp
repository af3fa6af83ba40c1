// Writes the generated seed corpora of fuzz_draco_upload and fuzz_request (the files are
// committed; run this again after changing it):
//   cmake --build build --target deform_fuzz_seeds
//   build/bin/deform_fuzz_seeds tests/fuzz/corpus
// corpus/draco_upload: small meshes in the project's own Draco writer (quantized and exact),
//   truncated copies, the decoder's answers to some of them (server::decoder_reply) and
//   broken variants of a good answer.
// corpus/request: serialized deform.fuzz.RequestCase messages, accepted and refused ones.
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>
#include <vector>

#include "fuzz_request.pb.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "server/draco_sandbox.h"

namespace {

namespace fs = std::filesystem;
namespace v1 = ::deform::v1;
using deform::fuzz::RequestCase;

int g_written = 0;

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    std::exit(1);
  }
  ++g_written;
}

std::string draco(const deform::TriangleMesh& mesh, int bits) {
  deform::WriteOptions options;
  options.draco_position_bits = bits;
  deform::Result<std::string> bytes =
      deform::write_mesh(deform::Mesh(mesh), deform::MeshFormat::Draco, options);
  if (!bytes.is_ok()) {
    std::fprintf(stderr, "Draco writer: %s\n", bytes.status().to_string().c_str());
    std::exit(1);
  }
  return std::move(bytes).value();
}

void draco_upload(const fs::path& dir) {
  const std::string cube = draco(deform::cube_surface(), 11);
  const std::string tetra = draco(deform::tetrahedron_surface(), 0);
  const std::string grid = draco(deform::grid(2, 2), 14);
  write_file(dir / "cube_q11.drc", cube);
  write_file(dir / "tetra_exact.drc", tetra);
  write_file(dir / "grid2x2_q14.drc", grid);
  write_file(dir / "cube_q11_half.drc", cube.substr(0, cube.size() / 2));
  write_file(dir / "cube_q11_minus1.drc", cube.substr(0, cube.size() - 1));
  write_file(dir / "tetra_exact_header.drc", tetra.substr(0, 16));

  // The decoder's answers: a mesh (4 vertices, 4 faces) and an error.
  const std::string ok = deform::server::decoder_reply(tetra);
  write_file(dir / "reply_tetra.bin", ok);
  write_file(dir / "reply_error_truncated.bin",
             deform::server::decoder_reply(cube.substr(0, cube.size() - 1)));
  // Broken variants of the good answer.
  write_file(dir / "reply_tetra_short.bin", ok.substr(0, ok.size() - 1));
  std::string bad_face = ok;
  const std::int32_t four = 4;  // = #V: out of range
  std::memcpy(bad_face.data() + bad_face.size() - 4, &four, 4);
  write_file(dir / "reply_tetra_bad_face.bin", bad_face);
  std::string huge = ok;
  const std::uint64_t many = 1ull << 40;
  std::memcpy(huge.data() + 8, &many, 8);
  write_file(dir / "reply_tetra_huge_count.bin", huge);
  std::string exhausted("DRCERR\0\0", 8);
  const std::uint32_t code = static_cast<std::uint32_t>(deform::ErrorCode::ResourceExhausted);
  exhausted.append(reinterpret_cast<const char*>(&code), 4);
  exhausted += "too many vertices";
  write_file(dir / "reply_error_exhausted.bin", exhausted);
}

v1::VertexGroup* add_group(google::protobuf::RepeatedPtrField<v1::VertexGroup>* groups,
                           const std::string& name, v1::VertexGroup::Role role,
                           std::initializer_list<std::uint32_t> vertices) {
  v1::VertexGroup* g = groups->Add();
  g->set_name(name);
  g->set_role(role);
  for (std::uint32_t v : vertices) g->add_vertices(v);
  return g;
}

v1::GroupTarget* add_affine(v1::HandleUpdate* u, const std::string& group,
                            std::initializer_list<double> m) {
  v1::GroupTarget* t = u->add_targets();
  t->set_group(group);
  for (double x : m) t->mutable_affine()->add_m(x);
  return t;
}

v1::GroupTarget* add_positions(v1::HandleUpdate* u, const std::string& group,
                               std::initializer_list<double> xyz) {
  v1::GroupTarget* t = u->add_targets();
  t->set_group(group);
  for (double x : xyz) t->mutable_positions()->add_xyz(x);
  return t;
}

v1::HandleUpdate* add_update(RequestCase& c, std::uint64_t sequence) {
  v1::HandleUpdate* u = c.add_updates();
  u->set_sequence(sequence);
  return u;
}

void add_arrays(RequestCase& c, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                const Eigen::MatrixX4i* T) {
  v1::MeshArrays* a = c.add_arrays();
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int k = 0; k < 3; ++k) a->add_positions(V(i, k));
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    for (int k = 0; k < 3; ++k) a->add_triangles(static_cast<std::uint32_t>(F(i, k)));
  if (T) {
    for (Eigen::Index i = 0; i < T->rows(); ++i)
      for (int k = 0; k < 4; ++k) a->add_tetrahedra(static_cast<std::uint32_t>((*T)(i, k)));
  }
}

void write_case(const fs::path& path, const RequestCase& c) {
  std::string bytes;
  {
    // Deterministic: map entries (options) in key order, so that a rerun rewrites the same files.
    google::protobuf::io::StringOutputStream stream(&bytes);
    google::protobuf::io::CodedOutputStream coded(&stream);
    coded.SetSerializationDeterministic(true);
    if (!c.SerializeToCodedStream(&coded)) std::exit(1);
  }
  write_file(path, bytes);
}

constexpr auto kFixed = v1::VertexGroup::ROLE_FIXED;
constexpr auto kHandle = v1::VertexGroup::ROLE_HANDLE;

void request(const fs::path& dir) {
  const deform::TriangleMesh cube = deform::cube_surface();  // the fixed mesh of file formats
  {
    // OBJ, default method (arap), header groups, an affine and a positions update.
    RequestCase c;
    c.mutable_header()->set_format(v1::MESH_FORMAT_OBJ);
    c.mutable_header()->set_label("seed");
    add_group(c.mutable_header()->mutable_groups(), "base", kFixed, {0, 1, 2});
    add_group(c.mutable_header()->mutable_groups(), "top", kHandle, {6, 7});
    add_affine(add_update(c, 1), "top", {1, 0, 0, 0.1, 0, 1, 0, 0, 0, 0, 1, 0.2});
    add_positions(add_update(c, 2), "top", {0, 1, 1.5, 1, 1, 1.5});
    write_case(dir / "obj_arap_updates.pb", c);
    // Near the edge: 8e307 * x + 8e307 is still finite, one byte more is not.
    c.clear_updates();
    add_affine(add_update(c, 3), "top", {8e307, 0, 0, 8e307, 0, 1, 0, 0, 0, 0, 1, 0});
    write_case(dir / "obj_affine_large.pb", c);
  }
  {
    // Raw arrays in two chunks, laplacian with options, groups by SetGroups.
    RequestCase c;
    c.mutable_header()->set_format(v1::MESH_FORMAT_ARRAYS);
    c.mutable_header()->set_method("laplacian");
    (*c.mutable_header()->mutable_options())["weights"] = "uniform";
    (*c.mutable_header()->mutable_options())["constraints"] = "soft";
    (*c.mutable_header()->mutable_options())["soft_weight"] = "10";
    add_arrays(c, cube.V, Eigen::MatrixX3i(0, 3), nullptr);
    add_arrays(c, Eigen::MatrixX3d(0, 3), cube.F, nullptr);
    add_group(c.mutable_set_groups()->mutable_groups(), "a", kFixed, {0});
    add_group(c.mutable_set_groups()->mutable_groups(), "h", kHandle, {7, 5});
    add_positions(add_update(c, 1), "h", {1, 1, 2, 1, 0, 2});
    write_case(dir / "arrays_laplacian_setgroups.pb", c);
  }
  {
    // STL (welded on reading), lse, explicit quantization, strict.
    RequestCase c;
    c.mutable_header()->set_format(v1::MESH_FORMAT_STL);
    c.mutable_header()->set_method("lse");
    c.mutable_header()->set_quantization(0.001);
    c.mutable_header()->set_strict(true);
    c.mutable_header()->set_total_bytes(684);
    add_group(c.mutable_header()->mutable_groups(), "f", kFixed, {0, 1});
    add_group(c.mutable_header()->mutable_groups(), "h", kHandle, {2});
    add_affine(add_update(c, 5), "h", {0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0});
    write_case(dir / "stl_lse_strict.pb", c);
  }
  {
    // A tetrahedral mesh as arrays (arap's per-element energy).
    const deform::TetMesh box = deform::tet_box(1, 1, 1);
    RequestCase c;
    c.mutable_header()->set_format(v1::MESH_FORMAT_ARRAYS);
    c.mutable_header()->set_method("arap");
    (*c.mutable_header()->mutable_options())["iterations"] = "3";
    // Explicit: the server fills in the triangle default (spokes_and_rims) otherwise, which
    // prepare_model refuses for a tetrahedral mesh.
    (*c.mutable_header()->mutable_options())["energy"] = "elements";
    add_arrays(c, box.V, Eigen::MatrixX3i(0, 3), &box.T);
    add_group(c.mutable_set_groups()->mutable_groups(), "floor", kFixed, {0});
    add_group(c.mutable_set_groups()->mutable_groups(), "tip", kHandle, {7});
    add_affine(add_update(c, 1), "tip", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0.5});
    write_case(dir / "arrays_tets_arap.pb", c);
  }
  {
    // An unreferenced vertex (held at rest, or a handle), cotan laplacian.
    Eigen::MatrixX3d V(9, 3);
    V.topRows(8) = cube.V;
    V.row(8) << 2, 2, 2;
    RequestCase c;
    c.mutable_header()->set_format(v1::MESH_FORMAT_ARRAYS);
    c.mutable_header()->set_method("laplacian");
    add_arrays(c, V, cube.F, nullptr);
    add_group(c.mutable_header()->mutable_groups(), "f", kFixed, {0});
    add_group(c.mutable_header()->mutable_groups(), "stray", kHandle, {8});
    add_group(c.mutable_header()->mutable_groups(), "h", kHandle, {7});
    v1::HandleUpdate* u = add_update(c, 1);
    add_positions(u, "stray", {3, 3, 3});
    add_affine(u, "h", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -0.25});
    write_case(dir / "arrays_unreferenced.pb", c);
  }
  {
    // DRACO (the cube as arrays here) and MEDIT, with SetGroups replacing the header's groups.
    RequestCase c;
    c.mutable_header()->set_format(v1::MESH_FORMAT_DRACO);
    add_group(c.mutable_header()->mutable_groups(), "f", kFixed, {3});
    add_group(c.mutable_header()->mutable_groups(), "h", kHandle, {4});
    add_group(c.mutable_set_groups()->mutable_groups(), "g", kHandle, {0, 6});
    add_group(c.mutable_set_groups()->mutable_groups(), "k", kFixed, {1});
    add_affine(add_update(c, 1), "g", {1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 1});
    write_case(dir / "draco_setgroups.pb", c);
    c.mutable_header()->set_format(v1::MESH_FORMAT_MEDIT);
    write_case(dir / "medit_setgroups.pb", c);
    c.mutable_header()->set_format(v1::MESH_FORMAT_OFF);
    c.mutable_header()->set_method("laplacian");
    write_case(dir / "off_setgroups.pb", c);
  }
  {
    // Refusals: bad groups and bad targets (each says why).
    RequestCase c;
    c.mutable_header()->set_format(v1::MESH_FORMAT_PLY);
    add_group(c.mutable_header()->mutable_groups(), "f", kFixed, {0, 1});
    add_group(c.mutable_header()->mutable_groups(), "h", kHandle, {3});
    add_group(c.mutable_set_groups()->mutable_groups(), "", kHandle, {1});
    add_affine(add_update(c, 1), "nope", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0});
    add_affine(add_update(c, 2), "f", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0});
    add_affine(add_update(c, 3), "h", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1});
    v1::HandleUpdate* twice = add_update(c, 4);
    add_positions(twice, "h", {0, 0, 0});
    add_positions(twice, "h", {0, 0, 0});
    add_positions(add_update(c, 5), "h", {0, 0});
    add_update(c, 6)->add_targets()->set_group("h");
    write_case(dir / "ply_refused_targets.pb", c);

    RequestCase g;
    g.mutable_header()->set_format(v1::MESH_FORMAT_OBJ);
    add_group(g.mutable_header()->mutable_groups(), "f", kFixed, {0, 8});
    write_case(dir / "obj_group_out_of_range.pb", g);
    g.mutable_header()->clear_groups();
    add_group(g.mutable_header()->mutable_groups(), "f", kFixed, {0, 1});
    add_group(g.mutable_header()->mutable_groups(), "h", kHandle, {1});
    write_case(dir / "obj_groups_overlap.pb", g);
    g.mutable_header()->clear_groups();
    add_group(g.mutable_header()->mutable_groups(), "all", kFixed, {0, 1, 2, 3, 4, 5, 6, 7});
    write_case(dir / "obj_all_constrained.pb", g);
    g.mutable_header()->clear_groups();
    add_group(g.mutable_header()->mutable_groups(), "x", v1::VertexGroup::ROLE_UNSPECIFIED, {0});
    write_case(dir / "obj_role_unspecified.pb", g);
  }
  {
    // Header refusals.
    RequestCase c;
    c.mutable_header()->set_format(v1::MESH_FORMAT_OBJ);
    c.mutable_header()->set_method("nope");
    write_case(dir / "header_unknown_method.pb", c);
    c.mutable_header()->set_method("arap");
    c.mutable_header()->set_format(v1::MESH_FORMAT_UNSPECIFIED);
    write_case(dir / "header_no_format.pb", c);
    c.mutable_header()->set_format(v1::MESH_FORMAT_OBJ);
    c.mutable_header()->set_total_bytes(1ull << 40);
    write_case(dir / "header_too_large.pb", c);
    c.mutable_header()->set_total_bytes(0);
    (*c.mutable_header()->mutable_options())["iterations"] = "0";
    write_case(dir / "header_bad_option.pb", c);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR (tests/fuzz/corpus)\n", argv[0]);
    return 2;
  }
  const fs::path root = argv[1];
  fs::create_directories(root / "draco_upload");
  fs::create_directories(root / "request");
  draco_upload(root / "draco_upload");
  request(root / "request");
  std::printf("wrote %d files under %s\n", g_written, root.c_str());
  return 0;
}
