// Strangers stay out: bearer tokens checked by the interceptor, sessions owned by their
// creator, TLS and mutual TLS with certificates made here by openssl.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "client/client.h"
#include "mesh/primitives.h"
#include "server/server.h"
#include "server/server_test_util.h"

namespace deform {
namespace {

using namespace deform::testing;  // the client names and the server test helpers

std::string temp_folder() {
  std::string p = (std::filesystem::temp_directory_path() / "deform-sec-XXXXXX").string();
  EXPECT_NE(mkdtemp(p.data()), nullptr);
  return p;
}

std::unique_ptr<server::DeformServer> start(server::ServerOptions o) {
  o.solver_threads = 1;
  return testing::start_server(o);
}

DeformClient connect(const server::DeformServer& s, client::ConnectOptions o = {}) {
  o.address = s.address();
  o.timeout = std::chrono::milliseconds(5000);
  return DeformClient(o);
}

std::string create_session(DeformClient& c, grpc::Status* status) {
  const TriangleMesh m = grid(4, 4);
  v1::CreateSessionHeader h;
  h.set_method("laplacian");
  v1::VertexGroup* g = h.add_groups();
  g->set_name("corner");
  g->set_role(v1::VertexGroup::ROLE_FIXED);
  g->add_vertices(0);
  v1::CreateSessionResponse r;
  *status = c.create_session(client::upload_from_mesh(m), h, &r);
  return r.session_id();
}

TEST(Security, BearerTokensAndSessionOwnership) {
  const std::string dir = temp_folder();
  {
    std::ofstream t(dir + "/tokens");
    t << "# token identity\nalice-0123456789abcdef alice\nbob-0123456789abcdef bob\n";
  }
  server::ServerOptions o;
  o.security.tokens_file = dir + "/tokens";
  auto server = start(o);
  ASSERT_TRUE(server);

  DeformClient anonymous = connect(*server);
  v1::ListMethodsResponse methods;
  EXPECT_EQ(anonymous.list_methods(&methods).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  bool serving = false;
  EXPECT_TRUE(anonymous.health("", &serving).ok()) << "health checks stay open";
  EXPECT_TRUE(serving);

  client::ConnectOptions wrong;
  wrong.token = "mallory-0123456789abcdef";
  DeformClient mallory = connect(*server, wrong);
  const grpc::Status denied = mallory.list_methods(&methods);
  EXPECT_EQ(denied.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_NE(denied.error_message().find("unknown bearer token"), std::string::npos);
  grpc::Status s;
  create_session(mallory, &s);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);

  client::ConnectOptions a, b;
  a.token = "alice-0123456789abcdef";
  b.token = "bob-0123456789abcdef";
  DeformClient alice = connect(*server, a), bob = connect(*server, b);
  ASSERT_TRUE(alice.list_methods(&methods).ok());
  v1::ServerInfo server_info;
  ASSERT_TRUE(alice.server_info(&server_info).ok());
  EXPECT_TRUE(server_info.auth_required());
  EXPECT_FALSE(server_info.tls());
  const std::string id = create_session(alice, &s);
  ASSERT_TRUE(s.ok()) << client::describe(s);

  v1::SessionInfo info;
  EXPECT_TRUE(alice.get_session(id, &info).ok());
  EXPECT_EQ(bob.get_session(id, &info).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  v1::SetGroupsResponse groups;
  EXPECT_EQ(bob.set_groups(id, {}, &groups).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(bob.close_session(id).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  v1::Attach attach;
  attach.set_session_id(id);
  std::unique_ptr<client::EditClient> edit;
  EXPECT_EQ(client::EditClient::open(bob, attach, &edit).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(client::EditClient::open(anonymous, attach, &edit).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(bob.list_sessions(&listed).ok());
  EXPECT_EQ(listed.sessions_size(), 0) << "bob must not see alice's sessions";
  ASSERT_TRUE(alice.list_sessions(&listed).ok());
  EXPECT_EQ(listed.sessions_size(), 1);
  ASSERT_TRUE(client::EditClient::open(alice, attach, &edit).ok());
  EXPECT_TRUE(edit->finish().ok());
  EXPECT_TRUE(alice.close_session(id).ok());
  server->shutdown(std::chrono::milliseconds(100));
  std::filesystem::remove_all(dir);
}

TEST(Security, BadTokenFilesAreRefusedAtStart) {
  const std::string dir = temp_folder();
  {
    std::ofstream t(dir + "/tokens");
    t << "short alice\n";
  }
  server::ServerOptions o;
  o.address = "127.0.0.1:0";
  o.security.tokens_file = dir + "/tokens";
  auto s = server::DeformServer::start(o);
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.status().message().find("line 1"), std::string::npos) << s.status().message();
  std::filesystem::remove_all(dir);
}

class Tls : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = temp_folder();
    const std::string d = dir_;
    const std::string script = "cd " + d +
                               " && "
                               "openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out "
                               "ca.pem -days 2 -subj /CN=deform-test-ca && "
                               "openssl req -newkey rsa:2048 -nodes -keyout server.key -out "
                               "server.csr -subj /CN=localhost && "
                               "printf 'subjectAltName=DNS:localhost,IP:127.0.0.1' > san.ext && "
                               "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key "
                               "-CAcreateserial -out server.pem -days 2 "
                               "-extfile san.ext && "
                               "openssl req -newkey rsa:2048 -nodes -keyout client.key -out "
                               "client.csr -subj /CN=client1 && "
                               "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key "
                               "-CAcreateserial -out client.pem -days 2";
    ok_ = std::system((script + " > openssl.log 2>&1").c_str()) == 0;
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  void SetUp() override {
    if (!ok_) GTEST_SKIP() << "openssl could not make test certificates";
  }
  // Options of a server with the test certificate and key.
  static server::ServerOptions server_tls() {
    server::ServerOptions o;
    o.security.tls_cert = dir_ + "/server.pem";
    o.security.tls_key = dir_ + "/server.key";
    return o;
  }
  static std::string dir_;
  static bool ok_;
};
std::string Tls::dir_;
bool Tls::ok_ = false;

TEST_F(Tls, ServerTlsNeedsATrustingClient) {
  auto server = start(server_tls());
  ASSERT_TRUE(server);
  client::ConnectOptions tls;
  tls.tls_ca = dir_ + "/ca.pem";
  DeformClient good = connect(*server, tls);
  v1::ListMethodsResponse methods;
  EXPECT_TRUE(good.list_methods(&methods).ok());
  v1::ServerInfo info;
  ASSERT_TRUE(good.server_info(&info).ok());
  EXPECT_TRUE(info.tls());
  EXPECT_FALSE(info.mutual_tls());
  EXPECT_FALSE(info.auth_required());
  EXPECT_EQ(info.listen_address(), server->address());
  client::ConnectOptions no_retry;  // the refusal itself, not 20 s of retrying it
  no_retry.retry_for = std::chrono::milliseconds(0);
  DeformClient plain = connect(*server, no_retry);
  EXPECT_EQ(plain.list_methods(&methods).error_code(), grpc::StatusCode::UNAVAILABLE);
  server->shutdown(std::chrono::milliseconds(100));
}

TEST_F(Tls, MutualTlsNamesTheCallerByItsCertificate) {
  server::ServerOptions o = server_tls();
  o.security.tls_client_ca = dir_ + "/ca.pem";
  auto server = start(o);
  ASSERT_TRUE(server);
  client::ConnectOptions without_cert;
  without_cert.tls_ca = dir_ + "/ca.pem";
  without_cert.retry_for = std::chrono::milliseconds(0);  // the refusal, not retries of it
  DeformClient stranger = connect(*server, without_cert);
  v1::ListMethodsResponse methods;
  EXPECT_EQ(stranger.list_methods(&methods).error_code(), grpc::StatusCode::UNAVAILABLE);

  client::ConnectOptions with_cert = without_cert;
  with_cert.tls_cert = dir_ + "/client.pem";
  with_cert.tls_key = dir_ + "/client.key";
  DeformClient client1 = connect(*server, with_cert);
  v1::ServerInfo info;
  ASSERT_TRUE(client1.server_info(&info).ok());
  EXPECT_TRUE(info.tls() && info.mutual_tls());
  grpc::Status s;
  const std::string id = create_session(client1, &s);
  ASSERT_TRUE(s.ok()) << client::describe(s);
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(client1.list_sessions(&listed).ok());
  ASSERT_EQ(listed.sessions_size(), 1);
  EXPECT_EQ(listed.sessions(0).session_id(), id);
  server->shutdown(std::chrono::milliseconds(100));
}

TEST(Security, MisconfiguredTlsIsRefusedAtStart) {
  server::ServerOptions o;
  o.address = "127.0.0.1:0";
  o.security.tls_client_ca = "/nonexistent/ca.pem";
  auto s = server::DeformServer::start(o);
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.status().message().find("--tls-cert"), std::string::npos);
}

}  // namespace
}  // namespace deform
