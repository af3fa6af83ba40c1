#include "server/metrics.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <prometheus/collectable.h>
#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/metric_family.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

namespace deform::server {
namespace {

using prometheus::Histogram;

Histogram::BucketBoundaries latency_buckets() {
  // 0.5 ms .. 5 s, roughly x2 per bucket.
  return {0.0005, 0.001, 0.002, 0.004, 0.006, 0.008, 0.010, 0.015, 0.020, 0.030,
          0.050,  0.075, 0.1,   0.15,  0.2,   0.3,   0.5,   1.0,   2.0,   5.0};
}

// Sessions by state, computed when Prometheus scrapes.
class SessionGauge : public prometheus::Collectable {
 public:
  std::vector<prometheus::MetricFamily> Collect() const override {
    prometheus::MetricFamily f;
    f.name = "deform_sessions";
    f.help = "Sessions held, by state (ready: no groups; factorized; editing: a stream attached)";
    f.type = prometheus::MetricType::Gauge;
    std::map<std::string, double> values;
    {
      std::lock_guard lock(mu);
      if (source) values = source();
    }
    for (const auto& [state, v] : values) {
      prometheus::ClientMetric m;
      m.label.push_back({"state", state});
      m.gauge.value = v;
      f.metric.push_back(std::move(m));
    }
    return {f};
  }
  mutable std::mutex mu;
  std::function<std::map<std::string, double>()> source;
};

// A minimal HTTP/1.0 server: GET /metrics answers the text exposition format, anything else
// 404. One thread serves every connection at once with poll(), so a slow or silent client
// delays no one: each connection has kRequestDeadline from its accept to send its request line
// and headers, and kTotalDeadline to be answered, whatever it trickles; at most
// kMaxConnections are open (more are closed at once). poll() wakes every 100 ms so that it
// stops promptly.
class MetricsHttpServer {
 public:
  using Render = std::function<std::string()>;
  static constexpr std::size_t kMaxConnections = 64;
  static constexpr auto kRequestDeadline = std::chrono::seconds(2);
  static constexpr auto kTotalDeadline = std::chrono::seconds(10);
  static constexpr std::size_t kMaxRequestBytes = 8192;

  ~MetricsHttpServer() { stop(); }

  bool start(const std::string& address, Render render, std::string* error) {
    const auto colon = address.rfind(':');
    if (colon == std::string::npos) {
      *error = "metrics address '" + address + "' is not host:port";
      return false;
    }
    const std::string host = address.substr(0, colon), port = address.substr(colon + 1);
    addrinfo hints{}, *res = nullptr;
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE;
    if (getaddrinfo(host.empty() ? nullptr : host.c_str(), port.c_str(), &hints, &res) != 0 ||
        !res) {
      *error = "cannot resolve metrics address '" + address + "'";
      return false;
    }
    fd_ = socket(res->ai_family, res->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, res->ai_protocol);
    const int one = 1;
    if (fd_ >= 0) setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (fd_ < 0 || bind(fd_, res->ai_addr, res->ai_addrlen) != 0 || listen(fd_, 128) != 0) {
      *error = "cannot listen on metrics address '" + address + "': " + std::strerror(errno);
      freeaddrinfo(res);
      if (fd_ >= 0) close(fd_);
      fd_ = -1;
      return false;
    }
    freeaddrinfo(res);
    sockaddr_storage bound{};
    socklen_t len = sizeof bound;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &len);
    port_ = ntohs(bound.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port
                                              : reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
    render_ = std::move(render);
    thread_ = std::thread([this] { run(); });
    return true;
  }

  void stop() {
    stopping_ = true;
    if (thread_.joinable()) thread_.join();
    for (const Connection& c : connections_) close(c.fd);
    connections_.clear();
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }

  int port() const { return port_; }

 private:
  using Clock = std::chrono::steady_clock;
  struct Connection {
    int fd;
    Clock::time_point accepted;
    std::string request;   // received so far
    std::string response;  // set once the request is complete
    std::size_t sent = 0;
    bool done = false;
  };

  void run() {
    std::vector<pollfd> fds;
    while (!stopping_) {
      fds.clear();
      fds.push_back({fd_, POLLIN, 0});
      for (const Connection& c : connections_) {
        fds.push_back({c.fd, static_cast<short>(c.response.empty() ? POLLIN : POLLOUT), 0});
      }
      if (poll(fds.data(), fds.size(), 100) < 0 && errno != EINTR) continue;
      // fds[i + 1] is connections_[i]: serve them before accepting (which appends).
      for (std::size_t i = 0; i < connections_.size(); ++i) {
        if (fds[i + 1].revents != 0 && !serve(connections_[i], fds[i + 1].revents))
          connections_[i].done = true;
      }
      const auto now = Clock::now();
      for (auto it = connections_.begin(); it != connections_.end();) {
        const bool late =
            now - it->accepted > (it->response.empty() ? kRequestDeadline : kTotalDeadline);
        if (it->done || late) {
          close(it->fd);
          it = connections_.erase(it);
        } else {
          ++it;
        }
      }
      if (fds[0].revents & POLLIN) accept_all();
    }
  }

  void accept_all() {
    for (int n = 0; n < 256; ++n) {  // bounded: poll again after a burst
      const int c = accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (c < 0) return;
      if (connections_.size() >= kMaxConnections) {
        close(c);  // over the cap: closed at once rather than queued behind the others
        continue;
      }
      connections_.push_back({c, Clock::now(), {}, {}, 0, false});
    }
  }

  // Reads or writes what the socket allows; false when the connection is finished.
  bool serve(Connection& c, short revents) {
    if (c.response.empty()) {
      if (revents & (POLLERR | POLLNVAL)) return false;
      char buf[2048];
      const ssize_t n = recv(c.fd, buf, sizeof buf, 0);
      if (n == 0) return false;
      if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
      c.request.append(buf, static_cast<std::size_t>(n));
      if (c.request.find("\r\n\r\n") == std::string::npos &&
          c.request.find("\n\n") == std::string::npos) {
        return c.request.size() < kMaxRequestBytes;
      }
      c.response = respond(c.request);
      revents = POLLOUT;  // try at once: a scrape is usually answered in one send
    }
    if (revents & (POLLERR | POLLHUP | POLLNVAL)) return false;
    const ssize_t n =
        send(c.fd, c.response.data() + c.sent, c.response.size() - c.sent, MSG_NOSIGNAL);
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
    c.sent += static_cast<std::size_t>(n);
    return c.sent < c.response.size();
  }

  std::string respond(const std::string& request) const {
    std::string body, status = "200 OK", type = "text/plain; version=0.0.4; charset=utf-8";
    if (request.rfind("GET /metrics ", 0) == 0 || request.rfind("GET /metrics?", 0) == 0) {
      body = render_();
    } else {
      status = "404 Not Found";
      type = "text/plain";
      body = "only GET /metrics is served here\n";
    }
    return "HTTP/1.0 " + status + "\r\nContent-Type: " + type +
           "\r\nContent-Length: " + std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" +
           body;
  }

  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
  Render render_;
  std::vector<Connection> connections_;  // only the serving thread touches it (and stop() after it)
};

}  // namespace

struct Metrics::Impl {
  std::shared_ptr<prometheus::Registry> registry = std::make_shared<prometheus::Registry>();
  std::shared_ptr<SessionGauge> sessions = std::make_shared<SessionGauge>();
  MetricsHttpServer http;

  prometheus::Family<Histogram>& solve_family = prometheus::BuildHistogram()
                                                    .Name("deform_solve_seconds")
                                                    .Help("Time of one solve (all its iterations)")
                                                    .Register(*registry);
  Histogram& solve = solve_family.Add({}, latency_buckets());
  prometheus::Family<Histogram>& iterations_family = prometheus::BuildHistogram()
                                                         .Name("deform_solver_iterations")
                                                         .Help("Iterations per solve")
                                                         .Register(*registry);
  Histogram& iterations =
      iterations_family.Add({}, Histogram::BucketBoundaries{1, 2, 4, 8, 16, 32, 64, 128, 256});
  prometheus::Family<Histogram>& queue_family =
      prometheus::BuildHistogram()
          .Name("deform_queue_seconds")
          .Help("Newest update received -> its solve started")
          .Register(*registry);
  Histogram& queue = queue_family.Add({}, latency_buckets());
  prometheus::Family<Histogram>& encode_family = prometheus::BuildHistogram()
                                                     .Name("deform_encode_seconds")
                                                     .Help("Frame encoding time, by frame kind")
                                                     .Register(*registry);
  prometheus::Family<Histogram>& frame_latency_family =
      prometheus::BuildHistogram()
          .Name("deform_update_to_frame_seconds")
          .Help("Update received -> frame covering it written")
          .Register(*registry);
  Histogram& update_to_frame = frame_latency_family.Add({}, latency_buckets());
  prometheus::Family<Histogram>& ack_latency_family =
      prometheus::BuildHistogram()
          .Name("deform_update_to_ack_seconds")
          .Help("Update received -> client acknowledged the frame covering it (end to end)")
          .Register(*registry);
  Histogram& update_to_ack = ack_latency_family.Add({}, latency_buckets());
  prometheus::Family<Histogram>& factorize_family =
      prometheus::BuildHistogram()
          .Name("deform_factorize_seconds")
          .Help("Factorization time when groups are set")
          .Register(*registry);
  Histogram& factorize = factorize_family.Add(
      {}, Histogram::BucketBoundaries{0.001, 0.01, 0.05, 0.1, 0.25, 0.5, 1, 2, 5, 10, 30});
  prometheus::Family<prometheus::Counter>& frames_family = prometheus::BuildCounter()
                                                               .Name("deform_frames_total")
                                                               .Help("Frames written, by kind")
                                                               .Register(*registry);
  prometheus::Family<prometheus::Counter>& bytes_family =
      prometheus::BuildCounter()
          .Name("deform_frame_bytes_total")
          .Help("Frame payload bytes written, by kind")
          .Register(*registry);
  prometheus::Family<prometheus::Counter>& updates_family = prometheus::BuildCounter()
                                                                .Name("deform_handle_updates_total")
                                                                .Help("Handle updates received")
                                                                .Register(*registry);
  prometheus::Counter& updates = updates_family.Add({});
  prometheus::Family<prometheus::Counter>& dropped_family =
      prometheus::BuildCounter()
          .Name("deform_handle_updates_dropped_total")
          .Help("Updates superseded before the solver saw them")
          .Register(*registry);
  prometheus::Counter& dropped = dropped_family.Add({});
  prometheus::Family<prometheus::Counter>& rejected_family =
      prometheus::BuildCounter()
          .Name("deform_rejected_requests_total")
          .Help("Failed calls and streams, by gRPC status code")
          .Register(*registry);
  prometheus::Family<prometheus::Counter>& mismatch_family =
      prometheus::BuildCounter()
          .Name("deform_checksum_mismatches_total")
          .Help("Acks whose checksum differed (answered by a keyframe)")
          .Register(*registry);
  prometheus::Counter& mismatches = mismatch_family.Add({});
  prometheus::Family<prometheus::Counter>& cutoff_family =
      prometheus::BuildCounter()
          .Name("deform_stream_cutoffs_total")
          .Help("Streams closed because their client stopped reading")
          .Register(*registry);
  prometheus::Counter& cutoffs = cutoff_family.Add({});
  prometheus::Family<prometheus::Counter>& snapshot_failure_family =
      prometheus::BuildCounter()
          .Name("deform_snapshot_failures_total")
          .Help("Session snapshots (--data-dir) that could not be written")
          .Register(*registry);
  prometheus::Counter& snapshot_failures = snapshot_failure_family.Add({});
  prometheus::Family<prometheus::Counter>& simulation_family =
      prometheus::BuildCounter()
          .Name("deform_simulation_frames_total")
          .Help(
              "Frames of simulated time of simulated sessions: integrated (each on its own or "
              "caught up by a later step), late (not delivered on their own), dropped (skipped "
              "to keep real time)")
          .Register(*registry);
  prometheus::Counter& sim_integrated = simulation_family.Add({{"outcome", "integrated"}});
  prometheus::Counter& sim_late = simulation_family.Add({{"outcome", "late"}});
  prometheus::Counter& sim_dropped = simulation_family.Add({{"outcome", "dropped"}});

  // deform_redis_up and deform_redis_errors_total, registered by the first set_redis_up (a
  // server without --redis has neither). Under mu.
  prometheus::Gauge* redis_up = nullptr;
  prometheus::Counter* redis_errors = nullptr;

  std::mutex mu;  // Family::Add is thread-safe; this only guards the maps of labelled children
  std::map<std::string, Histogram*> encode_by_kind;
  std::map<std::string, prometheus::Counter*> frames_by_kind, bytes_by_kind, rejected_by_code;
};

Metrics::Metrics() : impl_(std::make_unique<Impl>()) {}
Metrics::~Metrics() = default;

bool Metrics::serve(const std::string& address, std::string* error) {
  Impl* impl = impl_.get();
  return impl_->http.start(
      address,
      [impl] {
        std::vector<prometheus::MetricFamily> families = impl->registry->Collect();
        for (auto& f : impl->sessions->Collect()) families.push_back(std::move(f));
        std::ostringstream out;
        prometheus::TextSerializer().Serialize(out, families);
        return out.str();
      },
      error);
}

int Metrics::port() const {
  return impl_->http.port();
}

void Metrics::set_session_counter(std::function<std::map<std::string, double>()> by_state) {
  std::lock_guard lock(impl_->sessions->mu);
  impl_->sessions->source = std::move(by_state);
}

void Metrics::observe_solve(double seconds, int iterations) {
  impl_->solve.Observe(seconds);
  impl_->iterations.Observe(iterations);
}
void Metrics::observe_queue(double seconds) {
  impl_->queue.Observe(seconds);
}

void Metrics::observe_encode(const std::string& kind, double seconds, std::size_t bytes) {
  Histogram* h;
  prometheus::Counter *frames, *b;
  {
    std::lock_guard lock(impl_->mu);
    auto& eh = impl_->encode_by_kind[kind];
    if (!eh) eh = &impl_->encode_family.Add({{"kind", kind}}, latency_buckets());
    auto& fc = impl_->frames_by_kind[kind];
    if (!fc) fc = &impl_->frames_family.Add({{"kind", kind}});
    auto& bc = impl_->bytes_by_kind[kind];
    if (!bc) bc = &impl_->bytes_family.Add({{"kind", kind}});
    h = eh;
    frames = fc;
    b = bc;
  }
  h->Observe(seconds);
  frames->Increment();
  b->Increment(static_cast<double>(bytes));
}

void Metrics::observe_update_to_frame(double seconds) {
  impl_->update_to_frame.Observe(seconds);
}
void Metrics::observe_update_to_ack(double seconds) {
  impl_->update_to_ack.Observe(seconds);
}
void Metrics::observe_factorize(double seconds) {
  impl_->factorize.Observe(seconds);
}

void Metrics::count_update(bool dropped) {
  impl_->updates.Increment();
  if (dropped) impl_->dropped.Increment();
}

void Metrics::count_rejected(const char* code) {
  prometheus::Counter* c;
  {
    std::lock_guard lock(impl_->mu);
    auto& r = impl_->rejected_by_code[code];
    if (!r) r = &impl_->rejected_family.Add({{"code", code}});
    c = r;
  }
  c->Increment();
}

void Metrics::count_checksum_mismatch() {
  impl_->mismatches.Increment();
}
void Metrics::count_stream_cutoff() {
  impl_->cutoffs.Increment();
}
void Metrics::count_simulation(int integrated, std::uint64_t late, std::uint64_t dropped) {
  if (integrated > 0) impl_->sim_integrated.Increment(integrated);
  if (late > 0) impl_->sim_late.Increment(static_cast<double>(late));
  if (dropped > 0) impl_->sim_dropped.Increment(static_cast<double>(dropped));
}
void Metrics::count_snapshot_failure() {
  impl_->snapshot_failures.Increment();
}

void Metrics::set_redis_up(bool up) {
  std::lock_guard lock(impl_->mu);
  if (!impl_->redis_up) {
    impl_->redis_up = &prometheus::BuildGauge()
                           .Name("deform_redis_up")
                           .Help("1 while the session store (--redis) answers, else 0")
                           .Register(*impl_->registry)
                           .Add({});
    impl_->redis_errors = &prometheus::BuildCounter()
                               .Name("deform_redis_errors_total")
                               .Help("Calls to the session store (--redis) that failed")
                               .Register(*impl_->registry)
                               .Add({});
  }
  impl_->redis_up->Set(up ? 1 : 0);
}

void Metrics::count_redis_error() {
  std::lock_guard lock(impl_->mu);
  if (impl_->redis_errors) impl_->redis_errors->Increment();
}

}  // namespace deform::server
