// Reading deformd's Prometheus endpoint: fetch /metrics over HTTP and summarize histograms
// (count, mean, quantiles interpolated from buckets), counters and gauges.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace deform::client {

/// GET http://host:port/metrics. Returns false with the reason in *error.
bool fetch_metrics(const std::string& host, int port, std::string* body, std::string* error);

struct HistogramSummary {
  double count = 0, sum = 0;
  double p50 = 0, p90 = 0, p99 = 0;  ///< linear interpolation within buckets
  double mean() const { return count > 0 ? sum / count : 0; }
};

struct MetricsSummary {
  /// name{labels} -> histogram
  std::map<std::string, HistogramSummary> histograms;
  /// name{labels} -> value (counters and gauges)
  std::map<std::string, double> values;
};

/// Parses the Prometheus text format (the subset prometheus-cpp writes).
MetricsSummary summarize_metrics(const std::string& text);

/// `deformctl metrics`' table: every histogram with its unit, count, mean and quantiles, then
/// the deform_* counters and gauges. Histograms named *_seconds are shown in milliseconds (the
/// UNIT column says so on each row), *_bytes in bytes, others as counts. Columns are as wide as
/// their longest entry, so that long names with labels do not shift the numbers.
std::string format_metrics_summary(const MetricsSummary& summary);

}  // namespace deform::client
