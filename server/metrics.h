// Prometheus metrics of deformd (text format on an HTTP side port, /metrics). Queue time is
// kept apart from compute time, as Triton does; histograms rather than summaries so that they
// aggregate across servers.
//
// The metrics come from prometheus-cpp's core library; the endpoint is a small HTTP/1.0 server
// of our own rather than prometheus-cpp-pull: Debian's civetweb (under prometheus-cpp-pull)
// gives its workers 100 KiB stacks, and deformd's first scrape overflowed one inside
// getnameinfo() (SIGSEGV, reproduced here).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

namespace prometheus {
class Registry;
class Histogram;
class Counter;
template <typename T>
class Family;
}  // namespace prometheus

namespace deform::server {

class Metrics {
 public:
  Metrics();
  ~Metrics();
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;

  /// Serves /metrics on `address` ("127.0.0.1:9464"; port 0 picks one). Returns false (with
  /// the reason in *error) when it cannot listen.
  bool serve(const std::string& address, std::string* error);
  /// The port /metrics listens on, or 0.
  int port() const;

  /// Gauge of sessions by state, sampled at scrape time.
  void set_session_counter(std::function<std::map<std::string, double>()> by_state);

  void observe_solve(double seconds, int iterations);
  void observe_queue(double seconds);
  void observe_encode(const std::string& kind, double seconds, std::size_t bytes);
  void observe_update_to_frame(double seconds);
  void observe_update_to_ack(double seconds);
  void count_update(bool dropped);
  void count_rejected(const char* code);
  void count_checksum_mismatch();
  void count_stream_cutoff();
  void observe_factorize(double seconds);
  void count_snapshot_failure();
  /// The session store (--redis): deform_redis_up and deform_redis_errors_total, both absent
  /// until the first set_redis_up.
  void set_redis_up(bool up);
  void count_redis_error();
  /// Simulated sessions: frames of simulated time a step integrated, and the frames that came
  /// late and were dropped with it (sim_clock.h).
  void count_simulation(int integrated, std::uint64_t late, std::uint64_t dropped);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace deform::server
