#include "stream/quantization.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "common/index.h"

namespace deform {

Result<QuantizationGrid> QuantizationGrid::for_bounds(const BoundingBox& rest, double fraction) {
  if (!(fraction >= kMinFraction && fraction <= 1.0)) {
    std::ostringstream m;
    m << "quantization must be from 2^" << std::ilogb(kMinFraction) << " (" << kMinFraction
      << ") to 1, a fraction of the bounding-box diagonal (default 2^"
      << std::ilogb(kDefaultQuantization) << "), got " << fraction;
    return invalid_argument(m.str());
  }
  QuantizationGrid g;
  g.origin = rest.min;
  const double diag = rest.diagonal();
  g.step = (diag > 0 && std::isfinite(diag)) ? fraction * diag : fraction;
  return g;
}

int QuantizationGrid::quantize(const Eigen::MatrixX3d& X, GridState& out) const {
  const Eigen::Index n = X.rows();
  out.resize(to_size(3 * n));
  const double inv = 1.0 / step;
  int clamped = 0;
  for (int c = 0; c < 3; ++c) {
    const double* col = X.col(c).data();
    const double o = origin[c];
    for (Eigen::Index i = 0; i < n; ++i) {
      double q = std::nearbyint((col[i] - o) * inv);
      if (!(q >= -kLimit && q <= kLimit)) {  // also catches NaN
        q = std::isnan(q) ? 0.0 : std::clamp(q, double(-kLimit), double(kLimit));
        ++clamped;
      }
      out[3 * i + c] = static_cast<std::int32_t>(q);
    }
  }
  return clamped;
}

void QuantizationGrid::dequantize(const GridState& q, Eigen::MatrixX3d& X) const {
  const Eigen::Index n = static_cast<Eigen::Index>(q.size() / 3);
  X.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      X(i, c) = origin[c] + step * q[3 * i + c];
    }
  }
}

std::uint64_t state_checksum(const std::int32_t* q, std::size_t count) {
  // 64-bit multiply-xorshift over pairs of coordinates, then a final avalanche (splitmix64).
  std::uint64_t h = 0x9E3779B97F4A7C15ull ^ (count * 0xBF58476D1CE4E5B9ull);
  std::size_t i = 0;
  for (; i + 2 <= count; i += 2) {
    std::uint64_t w;
    std::memcpy(&w, q + i, sizeof w);
    w *= 0x87C37B91114253D5ull;
    w = (w << 31) | (w >> 33);
    h ^= w;
    h = ((h << 27) | (h >> 37)) * 5 + 0x52DCE729;
  }
  if (i < count) {
    std::uint64_t w = static_cast<std::uint32_t>(q[i]);
    h ^= w * 0x4CF5AD432745937Full;
  }
  h ^= h >> 30;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 27;
  h *= 0x94D049BB133111EBull;
  h ^= h >> 31;
  return h;
}

std::uint64_t state_checksum(const GridState& q) {
  return state_checksum(q.data(), q.size());
}

}  // namespace deform
