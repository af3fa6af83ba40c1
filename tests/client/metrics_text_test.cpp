// `deformctl metrics`' summary of a canned Prometheus text: quantiles from buckets, *_seconds
// histograms shown in milliseconds with the unit on their row, and columns that stay aligned
// whatever the length of the names.
#include "client/metrics_text.h"

#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

namespace deform::client {
namespace {

const char* kText = R"(# HELP deform_solve_seconds Solve time
# TYPE deform_solve_seconds histogram
deform_solve_seconds_bucket{le="0.001"} 0
deform_solve_seconds_bucket{le="0.01"} 10
deform_solve_seconds_bucket{le="+Inf"} 10
deform_solve_seconds_sum 0.05
deform_solve_seconds_count 10
deform_encode_seconds_bucket{kind="a_very_long_label_value_that_is_wider_than_fifty",le="0.002"} 4
deform_encode_seconds_bucket{kind="a_very_long_label_value_that_is_wider_than_fifty",le="+Inf"} 4
deform_encode_seconds_sum{kind="a_very_long_label_value_that_is_wider_than_fifty"} 0.004
deform_encode_seconds_count{kind="a_very_long_label_value_that_is_wider_than_fifty"} 4
deform_solver_iterations_bucket{le="10"} 2
deform_solver_iterations_bucket{le="+Inf"} 2
deform_solver_iterations_sum 12
deform_solver_iterations_count 2
# TYPE deform_frames_total counter
deform_frames_total 42
process_cpu_seconds_total 3
)";

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(MetricsText, SummarizesHistogramsFromBuckets) {
  const MetricsSummary m = summarize_metrics(kText);
  ASSERT_EQ(m.histograms.count("deform_solve_seconds"), 1u);
  const HistogramSummary& h = m.histograms.at("deform_solve_seconds");
  EXPECT_EQ(h.count, 10);
  EXPECT_DOUBLE_EQ(h.mean(), 0.005);
  EXPECT_NEAR(h.p50, 0.0055, 1e-12);  // halfway through the (0.001, 0.01] bucket
  EXPECT_EQ(m.values.at("deform_frames_total"), 42);
}

TEST(MetricsText, SecondsAreShownAsMillisecondsWithTheirUnitInAlignedColumns) {
  const std::string table = format_metrics_summary(summarize_metrics(kText));
  const std::vector<std::string> lines = lines_of(table);
  ASSERT_GE(lines.size(), 4u) << table;
  const std::string& header = lines[0];
  const auto mean_end = header.find("MEAN") + 4, p99_end = header.find("P99") + 3;
  ASSERT_NE(header.find("UNIT"), std::string::npos) << table;
  bool solve = false, iterations = false;
  for (std::size_t i = 1; i < lines.size() && !lines[i].empty(); ++i) {
    const std::string& l = lines[i];
    // Every row's numbers end where the header's titles end.
    EXPECT_EQ(l.size(), p99_end) << "row " << i << "\n" << table;
    ASSERT_GT(l.size(), mean_end);
    EXPECT_NE(l[mean_end - 1], ' ') << "row " << i << "\n" << table;
    EXPECT_EQ(l[mean_end], ' ') << "row " << i << "\n" << table;
    std::istringstream row(l);
    std::string name, unit;
    double count = 0, mean = 0;
    row >> name >> unit >> count >> mean;
    if (name == "deform_solve_seconds") {
      solve = true;
      EXPECT_EQ(unit, "ms");
      EXPECT_NEAR(mean, 5.0, 1e-9);  // 0.005 s
    }
    if (name == "deform_solver_iterations") {
      iterations = true;
      EXPECT_EQ(unit, "-");
      EXPECT_NEAR(mean, 6.0, 1e-9);  // not scaled
    }
  }
  EXPECT_TRUE(solve && iterations) << table;
  EXPECT_NE(table.find("deform_frames_total"), std::string::npos);
  EXPECT_EQ(table.find("process_cpu_seconds_total"), std::string::npos) << "only deform_*";
}

}  // namespace
}  // namespace deform::client
