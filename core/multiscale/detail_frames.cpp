#include "multiscale/detail_frames.h"

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <string>

#include "linalg/worker_pool.h"

namespace deform {
namespace {

// Row i of a #V x 3 column-major matrix.
inline Eigen::Vector3d row(const double* Y, Eigen::Index n, int i) {
  return {Y[i], Y[n + i], Y[2 * n + i]};
}

// The unit area-weighted normal of vertex i on Y; false when it is degenerate.
bool vertex_normal(const DetailEncoding& enc, const Eigen::MatrixX3d& Y, int i,
                   Eigen::Vector3d& n) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double scale = 0;
  const double* y = Y.data();
  const Eigen::Index rows = Y.rows();
  const Eigen::Vector3d yi = row(y, rows, i);
  for (int p = enc.face_start[i]; p < enc.face_start[i + 1]; ++p) {
    const Eigen::Vector3d ej = row(y, rows, enc.ring[2 * p]) - yi;
    const Eigen::Vector3d ek = row(y, rows, enc.ring[2 * p + 1]) - yi;
    sum += ej.cross(ek);
    scale += std::sqrt(ej.squaredNorm() * ek.squaredNorm());
  }
  const double length = sum.norm();
  if (!(length > kDegenerateFrame * scale)) return false;
  n = sum / length;
  return true;
}

// The unit tangent of edge e projected off n; false when it is degenerate.
bool tangent(const Eigen::Vector3d& e, const Eigen::Vector3d& n, Eigen::Vector3d& t) {
  t = e - e.dot(n) * n;
  const double length = t.norm();
  if (!(length > kDegenerateTangent * e.norm())) return false;
  t /= length;
  return true;
}

}  // namespace

std::size_t DetailEncoding::memory_bytes() const {
  return sizeof(*this) +
         (face_start.capacity() + faces.capacity() + ring.capacity() + reference.capacity()) * 4 +
         static_cast<std::size_t>(F.size()) * 4 +
         static_cast<std::size_t>(local.size() + offset.size()) * 8;
}

Result<DetailEncoding> encode_details(const Eigen::MatrixX3d& P, const Eigen::MatrixX3d& B,
                                      const Eigen::MatrixX3i& F) {
  const int n = static_cast<int>(P.rows());
  if (B.rows() != P.rows()) {
    return invalid_argument("the base has " + std::to_string(B.rows()) + " vertices, the surface " +
                            std::to_string(n));
  }
  if (!P.allFinite() || !B.allFinite())
    return invalid_argument("the surface or its base has a non-finite position");
  DetailEncoding enc;
  enc.vertex_count = n;
  enc.F = F;
  enc.face_start.assign(static_cast<std::size_t>(n) + 1, 0);
  for (int f = 0; f < F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int v = F(f, c);
      if (v < 0 || v >= n) {
        return invalid_argument("face " + std::to_string(f) + " has vertex id " +
                                std::to_string(v) + " outside [0, " + std::to_string(n) + ")");
      }
      if (F(f, (c + 1) % 3) == v)
        return invalid_argument("face " + std::to_string(f) + " repeats vertex " +
                                std::to_string(v));
      ++enc.face_start[static_cast<std::size_t>(v) + 1];
    }
  }
  for (int v = 0; v < n; ++v) enc.face_start[v + 1] += enc.face_start[v];
  enc.faces.resize(static_cast<std::size_t>(enc.face_start[n]));
  enc.ring.resize(2 * enc.faces.size());
  std::vector<int> fill(enc.face_start.begin(), enc.face_start.end() - 1);
  for (int f = 0; f < F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int p = fill[F(f, c)]++;
      enc.faces[p] = f;
      enc.ring[2 * p] = F(f, (c + 1) % 3);
      enc.ring[2 * p + 1] = F(f, (c + 2) % 3);
    }
  }

  enc.offset = P - B;
  enc.local.setZero(n, 3);
  enc.reference.assign(static_cast<std::size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d r = enc.offset.row(i).transpose();
    if (r.isZero(0)) continue;
    Eigen::Vector3d nrm, t, best_t;
    bool framed = vertex_normal(enc, B, i, nrm);
    double best = kDegenerateTangent;
    int reference = -1;
    for (int p = enc.face_start[i]; framed && p < enc.face_start[i + 1]; ++p) {
      for (int c = 0; c < 3; ++c) {
        const int j = F(enc.faces[p], c);
        if (j == i) continue;
        const Eigen::Vector3d e = (B.row(j) - B.row(i)).transpose();
        if (!tangent(e, nrm, t)) continue;
        const double ratio = (e - e.dot(nrm) * nrm).norm() / e.norm();
        if (ratio > best) best = ratio, reference = j, best_t = t;
      }
    }
    if (reference < 0) {
      ++enc.degenerate_at_rest;
      continue;
    }
    enc.reference[i] = reference;
    const Eigen::Vector3d s = nrm.cross(best_t);
    enc.local.row(i) << best_t.dot(r), s.dot(r), nrm.dot(r);
  }
  return enc;
}

int decode_details(const DetailEncoding& enc, const Eigen::MatrixX3d& Bd, Eigen::MatrixX3d& X,
                   WorkerPool* pool) {
  const int n = enc.vertex_count;
  if (X.rows() != n) X.resize(n, 3);
  constexpr int kBlock = 2048;
  std::atomic<int> degenerate_total{0};
  const double *b = Bd.data(), *offset = enc.offset.data(), *local = enc.local.data();
  double* out = X.data();
  parallel_blocks(pool, n, kBlock, [&](int, int begin, int end) {
    int degenerate = 0;
    for (int i = begin; i < end; ++i) {
      const int r = enc.reference[i];
      const Eigen::Vector3d bi = row(b, n, i);
      Eigen::Vector3d x;
      Eigen::Vector3d nrm, t;
      if (r < 0) {
        x = bi + row(offset, n, i);
      } else if (!vertex_normal(enc, Bd, i, nrm) || !tangent(row(b, n, r) - bi, nrm, t)) {
        x = bi + row(offset, n, i);
        ++degenerate;
      } else {
        x = bi + local[i] * t + local[n + i] * nrm.cross(t) + local[2 * n + i] * nrm;
      }
      out[i] = x.x(), out[n + i] = x.y(), out[2 * n + i] = x.z();
    }
    if (degenerate > 0) degenerate_total.fetch_add(degenerate, std::memory_order_relaxed);
  });
  return degenerate_total.load();
}

}  // namespace deform
