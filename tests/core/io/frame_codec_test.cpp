#include "io/frame_codec.h"

#include <gtest/gtest.h>

#include <random>
#include <string_view>
#include <vector>

#include "linalg/worker_pool.h"

namespace deform {
namespace {

TEST(DracoFrames, DensePointsRoundTripExactlyInOrder) {
  std::mt19937 rng{1};
  for (bool diff : {true, false}) {
    std::vector<std::int32_t> xyz(3 * 5000);
    for (auto& v : xyz) v = static_cast<std::int32_t>(rng() % 200000) - 100000;
    auto bytes = encode_draco_points(xyz.data(), 5000, {diff, 10});
    ASSERT_TRUE(bytes.is_ok()) << bytes.status().to_string();
    std::vector<std::int32_t> back;
    ASSERT_TRUE(decode_draco_points(*bytes, 5000, back).is_ok());
    EXPECT_EQ(back, xyz);
    EXPECT_EQ(decode_draco_points(*bytes, 4999, back).code(), ErrorCode::DataLoss);
  }
}

TEST(DracoFrames, SparseRoundTripsAndRejectsGarbage) {
  std::vector<std::int32_t> ids = {0, 3, 4, 100, 999};
  std::vector<std::int32_t> xyz = {1, -2, 3, 0, 0, 7, -9, 8, 1, 5, 5, 5, 0, 0, -1};
  auto bytes = encode_draco_sparse(ids, xyz);
  ASSERT_TRUE(bytes.is_ok());
  std::vector<std::int32_t> ids2, xyz2;
  ASSERT_TRUE(decode_draco_sparse(*bytes, 1000, ids2, xyz2).is_ok());
  EXPECT_EQ(ids2, ids);
  EXPECT_EQ(xyz2, xyz);
  EXPECT_EQ(decode_draco_sparse(*bytes, 500, ids2, xyz2).code(), ErrorCode::DataLoss);
  EXPECT_EQ(decode_draco_points("not a draco buffer", -1, xyz2).code(), ErrorCode::DataLoss);
}

TEST(DracoFrames, PartsRoundTripOnAPoolAndSerially) {
  std::mt19937 rng{2};
  std::vector<std::int32_t> xyz(3 * 5003);
  for (auto& v : xyz) v = static_cast<std::int32_t>(rng() % 2000) - 1000;
  WorkerPool pool(2);
  for (WorkerPool* p : {static_cast<WorkerPool*>(nullptr), &pool}) {
    for (int parts : {1, 2, 3, 7}) {
      auto enc = encode_draco_points_parts(xyz.data(), 5003, parts, {}, p);
      ASSERT_TRUE(enc.is_ok()) << enc.status().to_string();
      ASSERT_EQ(static_cast<int>(enc->size()), parts);
      std::vector<std::string_view> views(enc->begin(), enc->end());
      std::vector<std::int32_t> back;
      ASSERT_TRUE(decode_draco_points_parts(views, 5003, back, p).is_ok());
      EXPECT_EQ(back, xyz) << parts << " parts";
      EXPECT_EQ(decode_draco_points_parts(views, 5002, back, p).code(), ErrorCode::DataLoss);
      if (parts > 1) {
        views[1] = "garbage";
        const Status s = decode_draco_points_parts(views, 5003, back, p);
        EXPECT_EQ(s.code(), ErrorCode::DataLoss);
        EXPECT_NE(s.message().find("part 1"), std::string::npos) << s.to_string();
      }
    }
  }
  // Sparse: ids split across parts; parts whose ids do not increase across them are refused.
  std::vector<std::int32_t> ids, values;
  for (int i = 0; i < 5003; i += 3) ids.push_back(i), values.insert(values.end(), {i % 7, -1, 2});
  for (int parts : {1, 2, 5}) {
    auto enc = encode_draco_sparse_parts(ids, values, parts, {}, &pool);
    ASSERT_TRUE(enc.is_ok());
    std::vector<std::string_view> views(enc->begin(), enc->end());
    std::vector<std::int32_t> ids2, values2;
    ASSERT_TRUE(decode_draco_sparse_parts(views, 5003, ids2, values2, &pool).is_ok());
    EXPECT_EQ(ids2, ids);
    EXPECT_EQ(values2, values);
    if (parts > 1) {
      std::swap(views[0], views[1]);
      EXPECT_EQ(decode_draco_sparse_parts(views, 5003, ids2, values2, &pool).code(),
                ErrorCode::DataLoss);
    }
  }
}

}  // namespace
}  // namespace deform
