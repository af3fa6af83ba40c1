// What the viewer does, apart from how it is asked: the loaded mesh, the camera, the editor
// model, the link to the server and the renderer, with one method per user action. The GLFW/ImGui
// front end (main.cpp) and the script runner (script_runner.h) both drive this class, so a
// scripted session exercises the same code a person's clicks do. Needs a current GL context
// (window or headless) for the renderer.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "client/client.h"
#include "client/scenario.h"
#include "client/viewer/camera.h"
#include "client/viewer/editor_model.h"
#include "client/viewer/remote_session.h"
#include "client/viewer/renderer.h"
#include "io/asset.h"

namespace deform::view {

class Viewer {
 public:
  /// Draws with `renderer` into a `width` x `height` view.
  Viewer(Renderer& renderer, int width, int height);

  /// Loads a mesh file, or a scenario (.json): its mesh, its groups as the fixed and handle
  /// selections (every moving group becomes part of the one handle group), its control
  /// structure and default method. Closes any session. Errors: those of the readers.
  Status load(const std::string& path);
  bool loaded() const { return asset_.has_value(); }

  /// Connects to a server and lists its methods. Errors: the server's (UNAVAILABLE...).
  Status connect(const client::ConnectOptions& options);
  bool connected() const { return session_ != nullptr; }
  const v1::ListMethodsResponse& methods() const { return methods_; }
  /// Chooses the method (by ListMethods name) and resets its options to the defaults; a
  /// free-form method (controls "cage" or "lattice") starts its session at once, since the
  /// control points to select come from the server; the camera then frames them too. Errors:
  /// NotFound (unknown method), and those of start_session.
  Status set_method(const std::string& name);
  const std::string& method() const { return method_; }
  /// Sets a method option (as a string, ListMethods' types) for the next session.
  void set_option(const std::string& key, const std::string& value);
  const std::map<std::string, std::string>& options() const { return options_; }
  void set_iterations(int n) { iterations_ = n; }
  /// Uploads the mesh and creates a session with the method and options (closing any previous
  /// session). Errors: FailedPrecondition (nothing loaded, not connected), and the server's.
  Status start_session();

  /// Selection in view pixels, on the points the groups select (vertices, or control points).
  void select_box(Role role, double x0, double y0, double x1, double y1);
  void select_brush(Role role, double x, double y, double radius);
  void select_ids(Role role, const std::vector<int>& ids);
  void clear(Role role);
  /// Moves the handles (translation in the view plane, or rotation about the view axis through
  /// their centroid) and streams the new target, starting the session and binding the groups
  /// first when needed. Errors: FailedPrecondition (no handle selected, not connected), the
  /// server's.
  Status drag(double dx, double dy);
  Status rotate(double degrees);

  /// Turns the camera (degrees, see CameraOptions) or resizes the view; the camera is refit.
  void set_view(double yaw_deg, double pitch_deg);
  void resize(int width, int height);
  /// Frames the camera on `box` instead of the loaded mesh's bounds (until the next load), so
  /// that pictures of two poses line up.
  void fit_to(const BoundingBox& box);
  double yaw() const { return camera_options_.yaw_deg; }
  double pitch() const { return camera_options_.pitch_deg; }

  /// Takes the newest frame from the server, if any, into the drawn positions.
  void update();
  /// Draws into the current framebuffer.
  void draw();
  /// Writes the 3-D view (no panels) as PNG. Errors: those of render_image and write_png.
  Status screenshot(const std::string& path);
  /// Writes the current positions as a mesh file (format from the extension; OBJ, OFF and PLY
  /// keep the loaded file's polygons and other lines). Errors: those of write_mesh_asset_file.
  Status save(const std::string& path);

  const Camera& camera() const { return camera_; }
  const EditorModel& model() const { return model_; }
  /// The positions drawn: rest until the first frame, then the server's newest.
  const Eigen::MatrixX3d& positions() const { return X_; }
  /// The selectable points as drawn: the mesh's positions, or the control points with the
  /// handles at their targets.
  Eigen::MatrixX3d points() const;
  bool uses_controls() const { return controls_; }
  RemoteSession* session() { return session_.get(); }
  /// Frames received since the newest update was sent (what `wait frames` counts).
  std::uint64_t frames_since_update() const;
  /// The loaded file (a scenario's path when one was loaded) and the server connected to.
  const std::string& mesh_path() const { return loaded_path_; }
  const std::string& address() const { return address_; }
  int vertex_count() const { return static_cast<int>(X_.rows()); }

 private:
  Status bind_if_stale();
  Status send_target();
  void refresh_highlight();
  const v1::Method* find_method(const std::string& name) const;

  Renderer& renderer_;
  CameraOptions camera_options_;
  Camera camera_;
  int width_, height_;
  std::optional<MeshAsset> asset_;
  std::optional<Scenario> scenario_;
  std::string mesh_path_;    // the mesh file (a scenario's mesh)
  std::string loaded_path_;  // what load() was given
  std::string address_;
  BoundingBox box_;
  Eigen::MatrixX3d X_;
  EditorModel model_;
  bool controls_ = false;            // the groups select control points (cage, lattice)
  std::vector<Role> pending_roles_;  // a scenario's selection, kept until its session is made

  std::unique_ptr<RemoteSession> session_;
  v1::ListMethodsResponse methods_;
  std::string method_ = "arap";
  std::map<std::string, std::string> options_;
  int iterations_ = 0;
  std::uint64_t bound_version_ = ~0ull;  // model groups version the server has
  std::uint64_t frame_version_ = 0;
  std::uint64_t frames_at_update_ = 0;
  bool sent_since_bind_ = false;
};

}  // namespace deform::view
