// Unauthenticated calls are refused on their headers, before their messages are read: a real
// deformd (a child process, so that its memory is its own) with tokens, over loopback, insecure
// and TLS.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "client/client.h"
#include "deform/v1/deform.grpc.pb.h"
#include "support/process.h"

namespace deform {
namespace {

namespace v1 = ::deform::v1;

constexpr std::size_t kBody = 32u << 20;  // 32 MiB

// A field of /proc/PID/status in KiB (VmRSS, VmHWM), or -1.
long status_kib(int pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1));
  }
  return -1;
}

std::string write_tokens(const std::string& dir) {
  const std::string path = dir + "/tokens";
  std::ofstream t(path);
  t << "alice-0123456789abcdef alice\n";
  return path;
}

std::unique_ptr<v1::Deformation::Stub> stub(
    const std::string& address, std::shared_ptr<grpc::ChannelCredentials> creds = nullptr) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  args.SetMaxReceiveMessageSize(-1);
  return v1::Deformation::NewStub(
      grpc::CreateCustomChannel(address, creds ? creds : grpc::InsecureChannelCredentials(), args));
}

void deadline(grpc::ClientContext& c, int seconds = 30) {
  c.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
}

grpc::Status big_deform(v1::Deformation::Stub& s, const std::string& token) {
  v1::DeformRequest request;
  request.set_format(v1::MESH_FORMAT_OBJ);
  request.set_method("laplacian");
  request.mutable_mesh()->assign(kBody, 'v');
  grpc::ClientContext c;
  deadline(c);
  if (!token.empty()) c.AddMetadata("authorization", "Bearer " + token);
  v1::DeformResponse response;
  return s.Deform(&c, request, &response);
}

grpc::Status big_upload(v1::Deformation::Stub& s, const std::string& token) {
  grpc::ClientContext c;
  deadline(c);
  if (!token.empty()) c.AddMetadata("authorization", "Bearer " + token);
  v1::CreateSessionResponse response;
  auto writer = s.CreateSession(&c, &response);
  v1::CreateSessionRequest header;
  header.mutable_header()->set_method("laplacian");
  header.mutable_header()->set_format(v1::MESH_FORMAT_OBJ);
  writer->Write(header);
  v1::CreateSessionRequest data;
  data.mutable_data()->assign(kBody, 'v');
  writer->Write(data);
  writer->WritesDone();
  return writer->Finish();
}

grpc::Status small_deform(v1::Deformation::Stub& s, const std::string& token) {
  v1::DeformRequest request;
  request.set_format(v1::MESH_FORMAT_OBJ);
  request.set_method("laplacian");
  request.set_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n");
  auto* g = request.add_groups();
  g->set_name("all");
  g->set_role(v1::VertexGroup::ROLE_FIXED);
  for (int i = 0; i < 3; ++i) g->add_vertices(i);
  grpc::ClientContext c;
  deadline(c);
  if (!token.empty()) c.AddMetadata("authorization", "Bearer " + token);
  v1::DeformResponse response;
  return s.Deform(&c, request, &response);
}

grpc::Status list_methods(v1::Deformation::Stub& s, const std::string& token) {
  grpc::ClientContext c;
  deadline(c, 10);
  if (!token.empty()) c.AddMetadata("authorization", "Bearer " + token);
  v1::ListMethodsRequest request;
  v1::ListMethodsResponse response;
  return s.ListMethods(&c, request, &response);
}

TEST(EarlyAuth, UnauthenticatedBigCallsAreRefusedBeforeTheirBodyIsRead) {
  const std::string dir = testing::temp_dir("early-auth");
  testing::Deformd server({"--tokens", write_tokens(dir)});
  auto s = stub(server.address());
  ASSERT_TRUE(list_methods(*s, "alice-0123456789abcdef").ok());  // connected, warmed up
  const long rss0 = status_kib(server.process().pid(), "VmRSS");
  const long hwm0 = status_kib(server.process().pid(), "VmHWM");
  ASSERT_GT(rss0, 0);

  // Before the fix each call's body was read (and parsed, a second copy) before the handler
  // refused it: 12 such calls raised the peak by 130 MiB and left RSS 47 MiB higher. Now only
  // the transport's buffers grow while the connection's flow-control window does: a few MiB
  // per call (10 at most seen), more under load, never a body.
  long peak = hwm0;
  const auto check_peak = [&](const char* what, long before) {
    const long now = status_kib(server.process().pid(), "VmHWM");
    EXPECT_LT(now - before, 24 * 1024)
        << what << ": the server buffered an unauthenticated 32 MiB body";
    return now;
  };
  for (std::string token : {"", "mallory-0123456789abcdef"}) {
    const grpc::Status d = big_deform(*s, token);
    EXPECT_EQ(d.error_code(), grpc::StatusCode::UNAUTHENTICATED) << d.error_message();
    peak = check_peak("Deform", peak);
    const grpc::Status u = big_upload(*s, token);
    EXPECT_EQ(u.error_code(), grpc::StatusCode::UNAUTHENTICATED) << u.error_message();
    peak = check_peak("CreateSession", peak);
    if (token.empty()) {
      EXPECT_NE(d.error_message().find("missing 'authorization: Bearer TOKEN' metadata"),
                std::string::npos);
    } else {
      EXPECT_NE(d.error_message().find("unknown bearer token"), std::string::npos)
          << d.error_message();
    }
  }
  const long rss1 = status_kib(server.process().pid(), "VmRSS");
  const long hwm1 = status_kib(server.process().pid(), "VmHWM");
  std::printf(
      "deformd VmRSS %ld -> %ld KiB, VmHWM (peak) %ld -> %ld KiB after 4 unauthenticated 32 MiB "
      "calls\n",
      rss0, rss1, hwm0, hwm1);
  EXPECT_LT(rss1 - rss0, 32 * 1024)
      << "unauthenticated calls left the server bigger by about a body";

  // Authenticated calls still work, on the same connection as on a new one.
  const grpc::Status ok = small_deform(*s, "alice-0123456789abcdef");
  EXPECT_TRUE(ok.ok()) << ok.error_code() << " " << ok.error_message();
  EXPECT_TRUE(small_deform(*stub(server.address()), "alice-0123456789abcdef").ok());
  std::filesystem::remove_all(dir);
}

TEST(EarlyAuth, HealthChecksStayOpen) {
  const std::string dir = testing::temp_dir("early-auth");
  testing::Deformd server({"--tokens", write_tokens(dir)});
  client::ConnectOptions o;
  o.address = server.address();
  o.timeout = std::chrono::milliseconds(10'000);
  client::DeformClient anonymous(o);
  bool serving = false;
  const grpc::Status h = anonymous.health("", &serving);
  EXPECT_TRUE(h.ok()) << h.error_message();
  EXPECT_TRUE(serving);
  EXPECT_EQ(list_methods(*stub(server.address()), "").error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  std::filesystem::remove_all(dir);
}

TEST(EarlyAuth, TlsRefusesUnauthenticatedCallsToo) {
  const std::string dir = testing::temp_dir("early-auth-tls");
  const std::string script =
      "cd " + dir +
      " && openssl req -x509 -newkey rsa:2048 -nodes -keyout server.key -out server.pem -days 2 "
      "-subj /CN=localhost -addext subjectAltName=DNS:localhost,IP:127.0.0.1 > openssl.log 2>&1";
  if (std::system(script.c_str()) != 0) GTEST_SKIP() << "openssl could not make a test certificate";
  testing::Deformd server({"--tokens", write_tokens(dir), "--tls-cert", dir + "/server.pem",
                           "--tls-key", dir + "/server.key"});
  std::ifstream in(dir + "/server.pem");
  std::stringstream pem;
  pem << in.rdbuf();
  grpc::SslCredentialsOptions o;
  o.pem_root_certs = pem.str();
  auto s = stub(server.address(), grpc::SslCredentials(o));
  ASSERT_TRUE(list_methods(*s, "alice-0123456789abcdef").ok());
  const long hwm0 = status_kib(server.process().pid(), "VmHWM");
  const grpc::Status d = big_deform(*s, "");
  EXPECT_EQ(d.error_code(), grpc::StatusCode::UNAUTHENTICATED) << d.error_message();
  const grpc::Status u = big_upload(*s, "mallory-0123456789abcdef");
  EXPECT_EQ(u.error_code(), grpc::StatusCode::UNAUTHENTICATED) << u.error_message();
  const long hwm1 = status_kib(server.process().pid(), "VmHWM");
  EXPECT_LT(hwm1 - hwm0, 24 * 1024) << "the server buffered an unauthenticated 32 MiB body";
  const grpc::Status ok = small_deform(*s, "alice-0123456789abcdef");
  EXPECT_TRUE(ok.ok()) << ok.error_code() << " " << ok.error_message();
  EXPECT_EQ(list_methods(*s, "").error_code(), grpc::StatusCode::UNAUTHENTICATED);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace deform
