// Payload codecs of Edit frames. Grid integers (see stream/quantization.h) are coded
// losslessly as a Draco point cloud with sequential encoding chosen explicitly: Draco's
// default for quantized point clouds is its kd-tree coder, which reorders points.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "stream/quantization.h"

namespace deform {

class WorkerPool;

struct DracoFrameOptions {
  /// Predict each point from the previous one (Draco's difference predictor). Pays off when
  /// neighbouring ids are near in space; `false` codes the values directly.
  bool predict_difference = true;
  /// Draco speed 0..10; barely changes size for sequential point clouds.
  int speed = 10;
};

/// Codes `count` points of 3 int32 each (interleaved) as a Draco point cloud whose POSITION
/// attribute holds the integers. Errors: Internal when Draco fails.
Result<std::string> encode_draco_points(const std::int32_t* xyz, int count,
                                        const DracoFrameOptions& options = {});
/// Decodes what encode_draco_points made. Errors: DataLoss when the buffer does not decode, or
/// holds another point count (`expected_count`, unless negative), component count or type.
Status decode_draco_points(std::string_view bytes, int expected_count,
                           std::vector<std::int32_t>& out);

/// Codes a sparse set of changes: sorted vertex ids plus 3 int32 per id, as a two-attribute
/// point cloud (GENERIC: id gaps, POSITION: values).
/// @pre ids strictly increasing, non-negative
Result<std::string> encode_draco_sparse(const std::vector<std::int32_t>& ids,
                                        const std::vector<std::int32_t>& xyz,
                                        const DracoFrameOptions& options = {});
/// Decodes encode_draco_sparse output. Errors: DataLoss for a malformed buffer or ids that are
/// not increasing or not below `vertex_count`.
Status decode_draco_sparse(std::string_view bytes, int vertex_count, std::vector<std::int32_t>& ids,
                           std::vector<std::int32_t>& xyz);

// Parts: a large frame is coded as several Draco point clouds, each a consecutive range of the
// points (dense) or of the entries (sparse), encoded and decoded concurrently; decoded and
// concatenated in order they give the single-buffer result. Range k of `parts` over `count`
// items is [k count / parts, (k + 1) count / parts).

/// encode_draco_points() in `parts` (>= 1) ranges, on `pool` when given (else serially).
Result<std::vector<std::string>> encode_draco_points_parts(const std::int32_t* xyz, int count,
                                                           int parts,
                                                           const DracoFrameOptions& options,
                                                           WorkerPool* pool);
/// Decodes parts made by encode_draco_points_parts (one part = decode_draco_points). Errors:
/// DataLoss naming the part, also when the parts' points do not add up to expected_count.
Status decode_draco_points_parts(const std::vector<std::string_view>& parts, int expected_count,
                                 std::vector<std::int32_t>& out, WorkerPool* pool);
/// encode_draco_sparse() in `parts` (>= 1) ranges of the entries.
Result<std::vector<std::string>> encode_draco_sparse_parts(const std::vector<std::int32_t>& ids,
                                                           const std::vector<std::int32_t>& xyz,
                                                           int parts,
                                                           const DracoFrameOptions& options,
                                                           WorkerPool* pool);
/// Decodes parts made by encode_draco_sparse_parts. Errors: as decode_draco_sparse, and ids
/// that do not increase across parts.
Status decode_draco_sparse_parts(const std::vector<std::string_view>& parts, int vertex_count,
                                 std::vector<std::int32_t>& ids, std::vector<std::int32_t>& xyz,
                                 WorkerPool* pool);

/// The Draco library version this build links ("1.5.5").
const char* draco_version();

}  // namespace deform
