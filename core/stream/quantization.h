// The integer grid that frames travel on. The server quantizes solved positions onto a
// per-session grid and keeps, per stream, the exact integers the client holds; the client
// reconstructs origin + step * q. A checksum over the integers proves both sides agree.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "common/status.h"
#include "mesh/mesh.h"

namespace deform {

/// Default quantization step as a fraction of the rest bounding-box diagonal.
inline constexpr double kDefaultQuantization = 1.0 / 16384.0;  // 2^-14

/// Vertex positions on the grid: 3 int32 per vertex, interleaved (x0 y0 z0 x1 ...).
using GridState = std::vector<std::int32_t>;

struct QuantizationGrid {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double step = 1.0;

  /// Largest |integer| a coordinate may take; positions beyond it are clamped and reported.
  /// (2^28 cells: 16384 diagonals at the default step; small enough that extrapolating two
  /// states, 2a - b, never overflows int32.)
  static constexpr std::int32_t kLimit = (1 << 28);
  /// The finest step, as a fraction of the diagonal: 2^-27, so that the grid still spans 2
  /// diagonals each way from the rest box's corner (a much finer one clamps every vertex).
  static constexpr double kMinFraction = 1.0 / (1 << 27);

  /// The grid of a session: origin at the rest box's minimum corner, step = fraction x
  /// diagonal (a degenerate box gets step = fraction). Errors: InvalidArgument when fraction
  /// is not in [kMinFraction, 1].
  static Result<QuantizationGrid> for_bounds(const BoundingBox& rest, double fraction);

  /// Quantizes #V x 3 positions into `out` (resized to 3 #V). Returns the number of
  /// coordinates that had to be clamped (0 normally; a vertex flew off the grid).
  int quantize(const Eigen::MatrixX3d& X, GridState& out) const;
  /// Reconstructs positions: origin + step * q.
  void dequantize(const GridState& q, Eigen::MatrixX3d& X) const;
  /// The largest error quantization can cause per vertex (half a cell diagonal).
  double max_error() const { return 0.5 * step * 1.7320508075688772; }
};

/// 64-bit checksum of a grid state (order- and value-sensitive; not cryptographic).
std::uint64_t state_checksum(const GridState& q);
std::uint64_t state_checksum(const std::int32_t* q, std::size_t count);

}  // namespace deform
