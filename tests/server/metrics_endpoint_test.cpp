// The /metrics endpoint under slow and silent clients: a real Metrics HTTP server on loopback,
// real sockets, the client's own fetch_metrics.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "client/metrics_text.h"
#include "common/timing.h"
#include "server/metrics.h"

namespace deform {
namespace {

int connect_to(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (fd >= 0 && connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

// Whether the server closed `fd` within `ms` (recv sees the end of the stream or a reset).
bool closed_within(int fd, int ms) {
  pollfd p{fd, POLLIN, 0};
  if (poll(&p, 1, ms) <= 0) return false;
  char c;
  return recv(fd, &c, 1, MSG_DONTWAIT) <= 0;
}

// Times one real scrape; fails the test if it does not return the body.
double scrape_ms(int port) {
  const auto t0 = Clock::now();
  std::string body, error;
  const bool ok = client::fetch_metrics("127.0.0.1", port, &body, &error);
  const double ms = ms_since(t0);
  EXPECT_TRUE(ok) << error;
  EXPECT_NE(body.find("deform_solve_seconds"), std::string::npos);
  return ms;
}

TEST(MetricsEndpoint, SlowAndSilentClientsDoNotDelayAScrape) {
  server::Metrics metrics;
  std::string error;
  ASSERT_TRUE(metrics.serve("127.0.0.1:0", &error)) << error;
  const int port = metrics.port();
  std::printf("idle scrape: %.1f ms\n", scrape_ms(port));

  // One client trickling its request a byte every 200 ms (for 3 s at most), and 50 silent ones.
  std::atomic<bool> stop{false};
  std::thread trickle([&] {
    const int fd = connect_to(port);
    const std::string request = "GET /metrics HTTP/1.0\r\nHost: x\r\n\r\n";
    for (std::size_t i = 0; i < request.size() && !stop; ++i) {
      if (send(fd, &request[i], 1, MSG_NOSIGNAL) != 1) break;
      for (int k = 0; k < 20 && !stop; ++k)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (fd >= 0) close(fd);
  });
  std::vector<int> silent;
  for (int i = 0; i < 50; ++i) {
    const int fd = connect_to(port);
    ASSERT_GE(fd, 0);
    silent.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // they are all accepted and open

  double worst = 0;
  for (int i = 0; i < 3; ++i) worst = std::max(worst, scrape_ms(port));
  std::printf("scrape with 50 silent connections and a trickling one open: %.1f ms (worst of 3)\n",
              worst);
  EXPECT_LT(worst, 1000);

  // Silent connections are dropped at the 2 s request deadline, not held.
  const auto t0 = Clock::now();
  EXPECT_TRUE(closed_within(silent.front(), 4000))
      << "a silent connection was kept past its deadline";
  EXPECT_LT(ms_since(t0), 3500);
  for (int fd : silent) close(fd);
  stop = true;
  trickle.join();
}

TEST(MetricsEndpoint, ConnectionsOverTheCapAreClosedAtOnce) {
  server::Metrics metrics;
  std::string error;
  ASSERT_TRUE(metrics.serve("127.0.0.1:0", &error)) << error;
  const int port = metrics.port();
  std::vector<int> open;
  for (int i = 0; i < 64; ++i) {
    const int fd = connect_to(port);
    ASSERT_GE(fd, 0);
    open.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const int excess = connect_to(port);
  ASSERT_GE(excess, 0);
  const auto t0 = Clock::now();
  EXPECT_TRUE(closed_within(excess, 1000)) << "a connection over the cap was kept open";
  EXPECT_LT(ms_since(t0), 1000);
  close(excess);
  for (int fd : open) close(fd);
  // Once they are gone, scrapes are served again.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_LT(scrape_ms(port), 1000);
}

}  // namespace
}  // namespace deform
