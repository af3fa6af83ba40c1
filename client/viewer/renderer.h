// Draws a mesh shaded (smooth normals, a head light, two-sided) with its fixed and handle
// vertices in colour, and optionally control points (cage or lattice) as dots. Needs a current
// OpenGL 3.3 core context: a GLFW window's or a headless one (headless_context.h). draw() paints
// the current framebuffer; render_image() paints an offscreen framebuffer of any size and reads
// it back, which is what screenshots use in both modes, so the panels never get into them.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <vector>

#include "client/viewer/camera.h"
#include "client/viewer/editor_model.h"
#include "client/viewer/image.h"
#include "common/status.h"

namespace deform::view {

/// RGB colours in [0, 1].
struct Palette {
  std::array<float, 3> background{0.16f, 0.17f, 0.19f};
  std::array<float, 3> surface{0.80f, 0.78f, 0.74f};
  std::array<float, 3> fixed{0.25f, 0.45f, 0.95f};
  std::array<float, 3> handle{1.00f, 0.55f, 0.10f};
};

/// The pixels of the current read framebuffer's (0, 0, width, height), top row first (GL's
/// rows start at the bottom).
Image read_pixels(int width, int height);

class Renderer {
 public:
  /// Compiles the shaders in the current context. Errors: Internal with the compiler's log.
  static Result<std::unique_ptr<Renderer>> create(const Palette& palette = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// The triangles to draw (#F x 3 ids into the positions); resets positions and colours.
  void set_triangles(const Eigen::MatrixX3i& F, int vertex_count);
  /// New positions (#V x 3, the count given to set_triangles); normals are recomputed.
  void set_positions(const Eigen::MatrixX3d& X);
  /// Colours by role, one per vertex (empty: all surface colour).
  void set_vertex_roles(const std::vector<Role>& roles);
  /// Control points drawn as dots on top, coloured by role (empty P: none).
  void set_points(const Eigen::MatrixX3d& P, const std::vector<Role>& roles);

  /// Clears and draws into the current framebuffer's (0, 0, width, height) viewport.
  void draw(const Camera& camera);
  /// Draws into an offscreen framebuffer of the camera's size and returns its pixels (top row
  /// first). Errors: Internal (incomplete framebuffer).
  Result<Image> render_image(const Camera& camera);

 private:
  Renderer() = default;
  void upload_colors();

  Palette palette_;
  unsigned program_ = 0, vao_ = 0, buffers_[4] = {0, 0, 0, 0};  // positions, normals, colors, ids
  unsigned point_vao_ = 0, point_buffers_[2] = {0, 0};          // positions, colors
  int index_count_ = 0, vertex_count_ = 0, point_count_ = 0;
  int uniform_mvp_ = -1, uniform_view_ = -1, uniform_lit_ = -1;
  Eigen::MatrixX3i F_;
  std::vector<Role> roles_;
};

}  // namespace deform::view
