#include "multiscale/detail_frames.h"

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <string>

#include "linalg/worker_pool.h"

namespace deform {
namespace {

// The unit area-weighted normal of vertex i on Y; false when it is degenerate.
bool vertex_normal(const DetailEncoding& enc, const Eigen::MatrixX3d& Y, int i,
                   Eigen::Vector3d& n) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double scale = 0;
  const Eigen::Vector3d yi = Y.row(i).transpose();
  for (int p = enc.face_start[i]; p < enc.face_start[i + 1]; ++p) {
    const int f = enc.faces[p];
    int c = 0;
    while (enc.F(f, c) != i) ++c;
    const Eigen::Vector3d ej = Y.row(enc.F(f, (c + 1) % 3)).transpose() - yi;
    const Eigen::Vector3d ek = Y.row(enc.F(f, (c + 2) % 3)).transpose() - yi;
    sum += ej.cross(ek);
    scale += ej.norm() * ek.norm();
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
  return sizeof(*this) + (face_start.capacity() + faces.capacity() + reference.capacity()) * 4 +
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
  std::vector<int> fill(enc.face_start.begin(), enc.face_start.end() - 1);
  for (int f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) enc.faces[fill[F(f, c)]++] = f;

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
  parallel_blocks(pool, n, kBlock, [&](int, int begin, int end) {
    int degenerate = 0;
    for (int i = begin; i < end; ++i) {
      const int r = enc.reference[i];
      if (r < 0) {
        X.row(i) = Bd.row(i) + enc.offset.row(i);
        continue;
      }
      Eigen::Vector3d nrm, t;
      if (!vertex_normal(enc, Bd, i, nrm) ||
          !tangent((Bd.row(r) - Bd.row(i)).transpose(), nrm, t)) {
        X.row(i) = Bd.row(i) + enc.offset.row(i);
        ++degenerate;
        continue;
      }
      const Eigen::Vector3d s = nrm.cross(t);
      X.row(i) = Bd.row(i) + enc.local(i, 0) * t.transpose() + enc.local(i, 1) * s.transpose() +
                 enc.local(i, 2) * nrm.transpose();
    }
    if (degenerate > 0) degenerate_total.fetch_add(degenerate, std::memory_order_relaxed);
  });
  return degenerate_total.load();
}

}  // namespace deform
