// The viewer's camera: a perspective view of a bounding box from a direction given by two orbit
// angles, framed so that the whole box fits the image. Pure math (Eigen), shared by the renderer
// (its matrices) and the editor model (screen-space selection and drags), so that what a
// person sees and what a box or drag in pixels selects and moves are the same projection.
//
// Pixel coordinates: x to the right, y down, (0, 0) the top-left corner of the image; a pixel's
// centre is at (x + 0.5, y + 0.5). World: the mesh's own units; at yaw = pitch = 0 the camera
// looks along -z (from +z), with +y up on the screen and +x to the right.
#pragma once

#include <Eigen/Core>

#include "mesh/mesh.h"

namespace deform::view {

struct CameraOptions {
  double yaw_deg = 0;     ///< orbit about the world y axis (positive turns the camera to +x)
  double pitch_deg = 0;   ///< orbit about the camera's x axis (positive looks from above)
  double fov_y_deg = 30;  ///< vertical field of view, degrees
  double margin = 1.05;   ///< the box's bounding sphere fills 1/margin of the smaller image side
};

class Camera {
 public:
  /// Frames `box` in a `width` x `height` image. @pre width, height > 0.
  static Camera fit(const BoundingBox& box, int width, int height, const CameraOptions& options);

  /// Column-major 4x4 matrices as OpenGL takes them.
  const Eigen::Matrix4f& view() const { return view_; }
  const Eigen::Matrix4f& projection() const { return projection_; }
  int width() const { return width_; }
  int height() const { return height_; }

  /// Pixel position (x, y) and NDC depth (-1 near .. 1 far) of a world point.
  Eigen::Vector3d project(const Eigen::Vector3d& world) const;
  /// Pixel positions (x, y) of each row of P (#P x 3) as #P x 2.
  Eigen::MatrixX2d project_points(const Eigen::MatrixX3d& P) const;
  /// The world point at pixel (x, y) and NDC depth `depth` (the inverse of project()).
  Eigen::Vector3d unproject(double x, double y, double depth) const;
  /// Unit vector from the scene towards the camera (the view axis, world).
  Eigen::Vector3d toward_eye() const { return toward_eye_; }
  Eigen::Vector3d eye() const { return eye_; }

 private:
  Eigen::Matrix4f view_, projection_;
  Eigen::Matrix4d view_projection_, inverse_;
  Eigen::Vector3d eye_, toward_eye_;
  int width_ = 0, height_ = 0;
};

}  // namespace deform::view
