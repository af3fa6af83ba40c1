#include "client/metrics_text.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

namespace deform::client {

bool fetch_metrics(const std::string& host, int port, std::string* body, std::string* error) {
  addrinfo hints{}, *res = nullptr;
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res) {
    *error = "cannot resolve " + host;
    return false;
  }
  const int fd = socket(res->ai_family, res->ai_socktype, res->ai_protocol);
  if (fd < 0 || connect(fd, res->ai_addr, res->ai_addrlen) != 0) {
    *error = "cannot connect to " + host + ":" + std::to_string(port) + ": " + std::strerror(errno);
    if (fd >= 0) close(fd);
    freeaddrinfo(res);
    return false;
  }
  freeaddrinfo(res);
  timeval tv{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  const std::string request = "GET /metrics HTTP/1.0\r\nHost: " + host + "\r\n\r\n";
  if (send(fd, request.data(), request.size(), 0) != static_cast<ssize_t>(request.size())) {
    *error = "cannot send the request";
    close(fd);
    return false;
  }
  std::string response;
  char buf[65536];
  for (;;) {
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    response.append(buf, static_cast<std::size_t>(n));
  }
  close(fd);
  const auto header_end = response.find("\r\n\r\n");
  if (response.rfind("HTTP/1.", 0) != 0 || header_end == std::string::npos) {
    *error = "not an HTTP response";
    return false;
  }
  if (response.find(" 200") > response.find("\r\n")) {
    *error = "HTTP error: " + response.substr(0, response.find("\r\n"));
    return false;
  }
  *body = response.substr(header_end + 4);
  return true;
}

namespace {

// `s` ends with `suffix` and has something before it.
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() > suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Splits `name{a="x",le="0.5"} 12` into the name, the labels without `le`, le, and the value.
bool parse_line(const std::string& line, std::string* name, std::string* labels, std::string* le,
                double* value) {
  const auto brace = line.find('{');
  const auto space = line.rfind(' ');
  if (space == std::string::npos) return false;
  std::string left = line.substr(0, space);
  try {
    *value = std::stod(line.substr(space + 1));
  } catch (...) {
    return false;
  }
  le->clear();
  labels->clear();
  if (brace == std::string::npos || brace > space) {
    *name = left;
    return true;
  }
  *name = left.substr(0, brace);
  const std::string inside = left.substr(brace + 1, left.rfind('}') - brace - 1);
  std::stringstream ss(inside);
  std::string part;
  while (std::getline(ss, part, ',')) {
    if (part.rfind("le=", 0) == 0) {
      *le = part.substr(4, part.size() - 5);
    } else if (!part.empty()) {
      *labels += (labels->empty() ? "" : ",") + part;
    }
  }
  return true;
}

double quantile(const std::vector<std::pair<double, double>>& buckets, double count, double q) {
  if (count <= 0 || buckets.empty()) return 0;
  const double target = q * count;
  double prev_bound = 0, prev_count = 0;
  for (const auto& [bound, cum] : buckets) {
    if (cum >= target) {
      if (std::isinf(bound)) return prev_bound;
      const double span = cum - prev_count;
      return span > 0 ? prev_bound + (bound - prev_bound) * (target - prev_count) / span : bound;
    }
    prev_bound = bound;
    prev_count = cum;
  }
  return prev_bound;
}

}  // namespace

MetricsSummary summarize_metrics(const std::string& text) {
  MetricsSummary out;
  std::map<std::string, std::vector<std::pair<double, double>>> buckets;
  std::stringstream ss(text);
  std::string line;
  while (std::getline(ss, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::string name, labels, le;
    double value = 0;
    if (!parse_line(line, &name, &labels, &le, &value)) continue;
    const std::string key_suffix = labels.empty() ? "" : "{" + labels + "}";
    auto ends = [&name](const char* suffix) { return ends_with(name, suffix); };
    if (ends("_bucket")) {
      const std::string base = name.substr(0, name.size() - 7) + key_suffix;
      buckets[base].emplace_back(le == "+Inf" ? INFINITY : std::stod(le), value);
    } else if (ends("_count") &&
               text.find(name.substr(0, name.size() - 6) + "_bucket") != std::string::npos) {
      out.histograms[name.substr(0, name.size() - 6) + key_suffix].count = value;
    } else if (ends("_sum") &&
               text.find(name.substr(0, name.size() - 4) + "_bucket") != std::string::npos) {
      out.histograms[name.substr(0, name.size() - 4) + key_suffix].sum = value;
    } else {
      out.values[name + key_suffix] = value;
    }
  }
  for (auto& [key, h] : out.histograms) {
    auto& b = buckets[key];
    std::sort(b.begin(), b.end());
    h.p50 = quantile(b, h.count, 0.50);
    h.p90 = quantile(b, h.count, 0.90);
    h.p99 = quantile(b, h.count, 0.99);
  }
  return out;
}

namespace {

// The histogram's base name (without labels).
std::string base_name(const std::string& key) {
  return key.substr(0, key.find('{'));
}

}  // namespace

std::string format_metrics_summary(const MetricsSummary& summary) {
  std::size_t name_width = std::string("HISTOGRAM").size();
  for (const auto& [name, h] : summary.histograms) name_width = std::max(name_width, name.size());
  std::size_t value_width = std::string("COUNTER / GAUGE").size();
  for (const auto& [name, v] : summary.values)
    if (name.rfind("deform_", 0) == 0) value_width = std::max(value_width, name.size());
  const int nw = static_cast<int>(name_width), vw = static_cast<int>(value_width);

  std::string out;
  char line[1024];
  auto add = [&](int n) {
    if (n > 0)
      out.append(line, std::min<std::size_t>(static_cast<std::size_t>(n), sizeof line - 1));
  };
  add(std::snprintf(line, sizeof line, "%-*s  %-5s %10s %12s %12s %12s %12s\n", nw, "HISTOGRAM",
                    "UNIT", "COUNT", "MEAN", "P50", "P90", "P99"));
  for (const auto& [name, h] : summary.histograms) {
    const std::string base = base_name(name);
    const bool seconds = ends_with(base, "_seconds");
    const double k = seconds ? 1000.0 : 1.0;
    const char* unit = seconds ? "ms" : ends_with(base, "_bytes") ? "bytes" : "-";
    add(std::snprintf(line, sizeof line, "%-*s  %-5s %10.0f %12.3f %12.3f %12.3f %12.3f\n", nw,
                      name.c_str(), unit, h.count, k * h.mean(), k * h.p50, k * h.p90, k * h.p99));
  }
  add(std::snprintf(line, sizeof line, "\n%-*s  %14s\n", vw, "COUNTER / GAUGE", "VALUE"));
  for (const auto& [name, v] : summary.values) {
    if (name.rfind("deform_", 0) != 0) continue;
    add(std::snprintf(line, sizeof line, "%-*s  %14.0f\n", vw, name.c_str(), v));
  }
  return out;
}

}  // namespace deform::client
