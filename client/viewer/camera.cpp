#include "client/viewer/camera.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace deform::view {

Camera Camera::fit(const BoundingBox& box, int width, int height, const CameraOptions& options) {
  Camera c;
  c.width_ = width;
  c.height_ = height;
  const double deg = std::numbers::pi / 180;
  const Eigen::Vector3d center = 0.5 * (box.min + box.max);
  const double radius = std::max(0.5 * box.diagonal(), 1e-12);
  const double yaw = options.yaw_deg * deg, pitch = options.pitch_deg * deg;
  // Direction from the centre to the eye: +z turned by yaw about y, then raised by pitch.
  const Eigen::Vector3d dir(std::sin(yaw) * std::cos(pitch), std::sin(pitch),
                            std::cos(yaw) * std::cos(pitch));
  const double aspect = static_cast<double>(width) / height;
  const double half_fov_y = 0.5 * options.fov_y_deg * deg;
  // The half angle of the narrower side decides the distance at which the sphere fits.
  const double half_fov = aspect >= 1 ? half_fov_y : std::atan(std::tan(half_fov_y) * aspect);
  const double distance = options.margin * radius / std::sin(half_fov);
  c.toward_eye_ = dir;
  c.eye_ = center + distance * dir;

  // Look-at: forward f, right s, up u (world y projected, or z when looking straight down).
  const Eigen::Vector3d f = -dir;
  const Eigen::Vector3d up = std::abs(dir.y()) > 0.999
                                 ? Eigen::Vector3d(Eigen::Vector3d::UnitZ() * -dir.y())
                                 : Eigen::Vector3d(Eigen::Vector3d::UnitY());
  const Eigen::Vector3d s = f.cross(up).normalized();
  const Eigen::Vector3d u = s.cross(f);
  Eigen::Matrix4d V = Eigen::Matrix4d::Identity();
  V.block<1, 3>(0, 0) = s.transpose();
  V.block<1, 3>(1, 0) = u.transpose();
  V.block<1, 3>(2, 0) = -f.transpose();
  V(0, 3) = -s.dot(c.eye_);
  V(1, 3) = -u.dot(c.eye_);
  V(2, 3) = f.dot(c.eye_);

  const double near_plane = std::max(distance - 1.5 * radius, 1e-3 * distance);
  const double far_plane = distance + 1.5 * radius;
  const double t = 1.0 / std::tan(half_fov_y);
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = t / aspect;
  P(1, 1) = t;
  P(2, 2) = -(far_plane + near_plane) / (far_plane - near_plane);
  P(2, 3) = -2 * far_plane * near_plane / (far_plane - near_plane);
  P(3, 2) = -1;

  c.view_ = V.cast<float>();
  c.projection_ = P.cast<float>();
  c.view_projection_ = P * V;
  c.inverse_ = c.view_projection_.inverse();
  return c;
}

Eigen::Vector3d Camera::project(const Eigen::Vector3d& world) const {
  const Eigen::Vector4d clip = view_projection_ * world.homogeneous();
  const Eigen::Vector3d ndc = clip.head<3>() / clip.w();
  // NDC y points up, pixel y down.
  return {(ndc.x() + 1) * 0.5 * width_, (1 - ndc.y()) * 0.5 * height_, ndc.z()};
}

Eigen::MatrixX2d Camera::project_points(const Eigen::MatrixX3d& P) const {
  Eigen::MatrixX2d out(P.rows(), 2);
  for (Eigen::Index i = 0; i < P.rows(); ++i) out.row(i) = project(P.row(i).transpose()).head<2>();
  return out;
}

Eigen::Vector3d Camera::unproject(double x, double y, double depth) const {
  const Eigen::Vector4d ndc(2 * x / width_ - 1, 1 - 2 * y / height_, depth, 1);
  const Eigen::Vector4d w = inverse_ * ndc;
  return w.head<3>() / w.w();
}

}  // namespace deform::view
