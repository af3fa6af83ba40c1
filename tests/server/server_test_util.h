// Helpers shared by the server tests (tests/server): the client names, a server on loopback,
// mesh uploads, opening an Edit stream on a session and the handle updates sent on it.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "client/client.h"
#include "deform/groups.h"
#include "io/mesh_io.h"
#include "server/server.h"

namespace deform::testing {

using client::DeformClient;
using client::EditClient;
using client::ReceivedFrame;

/// An upload of `m` written as `format` (`wire` on the wire); empty bytes, with a test failure,
/// when it cannot be written.
inline client::MeshUpload file_upload(const Mesh& m, MeshFormat format,
                                      ::deform::v1::MeshFormat wire) {
  client::MeshUpload up;
  up.format = wire;
  auto bytes = write_mesh(m, format);
  EXPECT_TRUE(bytes.is_ok()) << bytes.status().to_string();
  if (bytes.is_ok()) up.bytes = *bytes;
  return up;
}

/// Starts a server on a free loopback port (`o.address` is replaced); null, with a test failure,
/// when it does not start.
inline std::unique_ptr<server::DeformServer> start_server(server::ServerOptions o) {
  o.address = "127.0.0.1:0";
  auto s = server::DeformServer::start(o);
  EXPECT_TRUE(s.is_ok()) << s.status().to_string();
  return s.is_ok() ? std::move(s).value() : nullptr;
}

/// A client of `server` (address filled in from it).
inline std::unique_ptr<client::DeformClient> connect_to(const server::DeformServer& server,
                                                        client::ConnectOptions c = {}) {
  c.address = server.address();
  return std::make_unique<client::DeformClient>(c);
}

/// Polls the server's health until it answers SERVING (a server restoring its snapshots answers
/// NOT_SERVING first), for at most `tries` x `every`; true when it did.
inline bool wait_until_serving(client::DeformClient& c, int tries = 200,
                               std::chrono::milliseconds every = std::chrono::milliseconds(50)) {
  bool serving = false;
  for (int i = 0; i < tries && !serving; ++i) {
    (void)c.health("", &serving);
    if (!serving) std::this_thread::sleep_for(every);
  }
  return serving;
}

/// Opens an Edit stream on session `id`; `iterations` 0 keeps the method's option.
inline grpc::Status open_edit(client::DeformClient& c, const std::string& id,
                              std::unique_ptr<client::EditClient>* edit,
                              std::uint32_t iterations = 0,
                              const client::ResumePoint* resume = nullptr) {
  ::deform::v1::Attach a;
  a.set_session_id(id);
  a.set_iterations(iterations);
  return client::EditClient::open(c, a, edit, resume);
}

/// Groups by height: "base" (fixed), the vertices with z < below; "top" (a handle), those with
/// z > above.
inline std::vector<::deform::v1::VertexGroup> base_and_top(const Eigen::MatrixX3d& V, double below,
                                                           double above) {
  ::deform::v1::VertexGroup base, top;
  base.set_name("base");
  base.set_role(::deform::v1::VertexGroup::ROLE_FIXED);
  top.set_name("top");
  top.set_role(::deform::v1::VertexGroup::ROLE_HANDLE);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    if (V(v, 2) < below) base.add_vertices(static_cast<std::uint32_t>(v));
    if (V(v, 2) > above) top.add_vertices(static_cast<std::uint32_t>(v));
  }
  return {base, top};
}

/// Update `seq` moving group `group` to A * rest + t (A row-major 3x4 on the wire).
inline ::deform::v1::HandleUpdate group_update(std::uint64_t seq, const std::string& group,
                                               const Affine& A) {
  ::deform::v1::HandleUpdate u;
  u.set_sequence(seq);
  ::deform::v1::GroupTarget* t = u.add_targets();
  t->set_group(group);
  for (int i = 0; i < 12; ++i) t->mutable_affine()->add_m(A(i / 4, i % 4));
  return u;
}

/// Update `seq` translating group `group` by dx along x.
inline ::deform::v1::HandleUpdate translate_update(std::uint64_t seq, const std::string& group,
                                                   double dx) {
  Affine A = Affine::Identity();
  A(0, 3) = dx;
  return group_update(seq, group, A);
}

}  // namespace deform::testing
