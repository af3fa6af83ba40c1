#include "client/viewer/viewer.h"

#include <algorithm>
#include <filesystem>

#include "client/replay.h"
#include "client/viewer/image.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"

namespace deform::view {
namespace {

// A call's failure as a Status of the nearest category; the message keeps the gRPC code name.
Status from_grpc(const grpc::Status& s) {
  if (s.ok()) return Status::ok();
  std::string m = client::describe(s);
  switch (s.error_code()) {
    case grpc::StatusCode::INVALID_ARGUMENT: return invalid_argument(std::move(m));
    case grpc::StatusCode::FAILED_PRECONDITION: return failed_precondition(std::move(m));
    case grpc::StatusCode::NOT_FOUND: return not_found(std::move(m));
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return resource_exhausted(std::move(m));
    case grpc::StatusCode::CANCELLED:
    case grpc::StatusCode::DEADLINE_EXCEEDED: return cancelled(std::move(m));
    case grpc::StatusCode::UNIMPLEMENTED: return unimplemented(std::move(m));
    case grpc::StatusCode::UNAUTHENTICATED: return unauthenticated(std::move(m));
    case grpc::StatusCode::PERMISSION_DENIED: return permission_denied(std::move(m));
    case grpc::StatusCode::UNAVAILABLE: return unavailable(std::move(m));
    default: return internal_error(std::move(m));
  }
}

bool is_scenario(const std::string& path) {
  return std::filesystem::path(path).extension() == ".json";
}

// The triangles to draw: a surface's own, a volume's surface (its file's triangles, or the
// boundary of its tetrahedra).
Eigen::MatrixX3i drawn_triangles(const Mesh& mesh) {
  if (const auto* t = std::get_if<TetMesh>(&mesh))
    return t->F.rows() > 0 ? t->F : boundary_faces(t->T);
  return std::get<TriangleMesh>(mesh).F;
}

}  // namespace

Viewer::Viewer(Renderer& renderer, int width, int height)
    : renderer_(renderer), width_(width), height_(height) {
  camera_ = Camera::fit(box_, width_, height_, camera_options_);
}

Status Viewer::load(const std::string& path) {
  std::optional<Scenario> scenario;
  std::string mesh_path = path;
  if (is_scenario(path)) {
    DEFORM_ASSIGN_OR_RETURN(Scenario s, load_scenario(path));
    mesh_path = s.mesh_path;
    scenario = std::move(s);
  }
  DEFORM_ASSIGN_OR_RETURN(MeshAsset asset, read_mesh_asset_file(mesh_path));
  if (scenario && deform::vertex_count(asset.mesh) != scenario->vertices)
    return invalid_argument("scenario '" + path + "' declares " +
                            std::to_string(scenario->vertices) + " vertices, its mesh has " +
                            std::to_string(deform::vertex_count(asset.mesh)));
  if (session_) session_->close();
  asset_ = std::move(asset);
  scenario_ = std::move(scenario);
  mesh_path_ = mesh_path;
  loaded_path_ = path;
  X_ = deform::positions(asset_->mesh);
  box_ = bounding_box(X_);
  camera_ = Camera::fit(box_, width_, height_, camera_options_);
  renderer_.set_triangles(drawn_triangles(asset_->mesh), static_cast<int>(X_.rows()));
  renderer_.set_positions(X_);
  renderer_.set_points({}, {});
  model_ = EditorModel(X_);
  controls_ = false;
  bound_version_ = ~0ull;
  pending_roles_.clear();
  if (scenario_) {
    // The scenario's groups as the two selections; they index control points when the
    // scenario has a control structure, applied once the session reports those points.
    std::vector<Role> roles(
        static_cast<std::size_t>(scenario_->controls.kind == ControlKind::Vertices
                                     ? X_.rows()
                                     : std::max(scenario_->controls.points, 0)),
        Role::Free);
    for (const VertexGroup& g : scenario_->groups)
      for (const int v : g.vertices)
        if (v >= 0 && v < static_cast<int>(roles.size()))
          roles[v] = g.role == GroupRole::Fixed ? Role::Fixed : Role::Handle;
    pending_roles_ = std::move(roles);
    method_ = scenario_->default_method();
    if (scenario_->controls.kind == ControlKind::Vertices) {
      model_.assign_all(pending_roles_);
      pending_roles_.clear();
    }
  }
  refresh_highlight();
  return Status::ok();
}

Status Viewer::connect(const client::ConnectOptions& options) {
  auto session = std::make_unique<RemoteSession>(options);
  v1::ListMethodsResponse methods;
  DEFORM_RETURN_IF_ERROR(from_grpc(session->list_methods(&methods)));
  if (session_) session_->close();
  session_ = std::move(session);
  methods_ = std::move(methods);
  address_ = options.address;
  bound_version_ = ~0ull;
  // Known method: its defaults become the editable options.
  if (find_method(method_)) return set_method(method_);
  return Status::ok();
}

const v1::Method* Viewer::find_method(const std::string& name) const {
  for (const v1::Method& m : methods_.methods())
    if (m.name() == name) return &m;
  return nullptr;
}

Status Viewer::set_method(const std::string& name) {
  if (connected() && !find_method(name))
    return not_found("the server has no method '" + name + "'");
  method_ = name;
  options_.clear();
  if (const v1::Method* m = find_method(name)) {
    for (const auto& o : m->options()) options_[o.name()] = o.default_value();
    if (session_) session_->close();
    if (m->controls() == "cage" || m->controls() == "lattice") {
      if (loaded()) return start_session();
    } else if (controls_) {
      // Back to vertex groups: the mesh's vertices are the selectable points again.
      controls_ = false;
      model_ = EditorModel(deform::positions(asset_->mesh));
      fit_to(bounding_box(deform::positions(asset_->mesh)));
      renderer_.set_points({}, {});
      refresh_highlight();
    }
  }
  return Status::ok();
}

void Viewer::set_option(const std::string& key, const std::string& value) {
  options_[key] = value;
}

Status Viewer::start_session() {
  if (!loaded()) return failed_precondition("no mesh loaded");
  if (!session_) return failed_precondition("not connected to a server");
  client::MeshUpload upload;
  DEFORM_RETURN_IF_ERROR(from_grpc(client::load_upload(mesh_path_, &upload)));
  v1::CreateSessionHeader header;
  std::vector<client::AuxUpload> inputs;
  if (scenario_)
    DEFORM_RETURN_IF_ERROR(from_grpc(client::scenario_controls(*scenario_, &header, &inputs)));
  header.set_method(method_);
  for (const auto& [k, v] : options_) (*header.mutable_options())[k] = v;
  header.set_label("deform-view " + std::filesystem::path(mesh_path_).filename().string());
  DEFORM_RETURN_IF_ERROR(from_grpc(session_->create(upload, header, inputs)));
  bound_version_ = ~0ull;
  frame_version_ = 0;
  const v1::Controls& c = session_->created().controls();
  const bool controls = c.kind() == "cage" || c.kind() == "lattice";
  if (controls) {
    const int n = static_cast<int>(c.point_count());
    if (c.rest_positions_size() != 3 * n)
      return internal_error("the server did not return the control points' rest positions");
    Eigen::MatrixX3d P(n, 3);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) P(i, k) = c.rest_positions(3 * i + k);
    model_ = EditorModel(P);
    // Frame the control points too: a lattice's or cage's box is larger than the mesh's.
    box_ = bounding_box_union(bounding_box(deform::positions(asset_->mesh)), bounding_box(P));
    camera_ = Camera::fit(box_, width_, height_, camera_options_);
    model_.assign_all(pending_roles_);
  } else if (controls_) {
    model_ = EditorModel(deform::positions(asset_->mesh));
    fit_to(bounding_box(deform::positions(asset_->mesh)));
  }
  controls_ = controls;
  refresh_highlight();
  return Status::ok();
}

Eigen::MatrixX3d Viewer::points() const {
  if (!controls_) return X_;
  Eigen::MatrixX3d P = model_.rest();
  const std::vector<int> h = model_.ids(Role::Handle);
  const Eigen::MatrixX3d T = model_.handle_targets();
  for (std::size_t k = 0; k < h.size(); ++k) P.row(h[k]) = T.row(static_cast<Eigen::Index>(k));
  return P;
}

void Viewer::refresh_highlight() {
  if (controls_) {
    renderer_.set_vertex_roles({});
    renderer_.set_points(points(), model_.roles());
  } else {
    renderer_.set_vertex_roles(model_.roles());
  }
}

void Viewer::select_box(Role role, double x0, double y0, double x1, double y1) {
  if (model_.assign(model_.select_box(camera_, points(), x0, y0, x1, y1), role))
    refresh_highlight();
}

void Viewer::select_brush(Role role, double x, double y, double radius) {
  if (model_.assign(model_.select_brush(camera_, points(), x, y, radius), role))
    refresh_highlight();
}

void Viewer::select_ids(Role role, const std::vector<int>& ids) {
  if (model_.assign(ids, role)) refresh_highlight();
}

void Viewer::clear(Role role) {
  if (model_.clear(role)) refresh_highlight();
}

Status Viewer::bind_if_stale() {
  if (!session_) return failed_precondition("not connected to a server");
  if (model_.ids(Role::Handle).empty()) return failed_precondition("no handle selected");
  if (!session_->has_session()) DEFORM_RETURN_IF_ERROR(start_session());
  if (bound_version_ == model_.groups_version() && session_->streaming()) return Status::ok();
  DEFORM_RETURN_IF_ERROR(
      from_grpc(session_->bind(model_.ids(Role::Fixed), model_.ids(Role::Handle), iterations_)));
  bound_version_ = model_.groups_version();
  return Status::ok();
}

Status Viewer::send_target() {
  if (!session_->send(model_.transform())) {
    const std::string why = session_->stream_error();
    return unavailable("the Edit stream is broken" + (why.empty() ? "" : ": " + why));
  }
  if (controls_) renderer_.set_points(points(), model_.roles());
  return Status::ok();
}

Status Viewer::drag(double dx, double dy) {
  DEFORM_RETURN_IF_ERROR(bind_if_stale());
  model_.drag(camera_, dx, dy);
  return send_target();
}

Status Viewer::rotate(double degrees) {
  DEFORM_RETURN_IF_ERROR(bind_if_stale());
  model_.rotate(camera_, degrees);
  return send_target();
}

void Viewer::set_view(double yaw_deg, double pitch_deg) {
  camera_options_.yaw_deg = yaw_deg;
  camera_options_.pitch_deg = std::clamp(pitch_deg, -89.0, 89.0);
  camera_ = Camera::fit(box_, width_, height_, camera_options_);
}

void Viewer::resize(int width, int height) {
  if (width <= 0 || height <= 0 || (width == width_ && height == height_)) return;
  width_ = width;
  height_ = height;
  camera_ = Camera::fit(box_, width_, height_, camera_options_);
}

void Viewer::fit_to(const BoundingBox& box) {
  box_ = box;
  camera_ = Camera::fit(box_, width_, height_, camera_options_);
}

void Viewer::update() {
  if (!session_ || !loaded()) return;
  Eigen::MatrixX3d X;
  if (session_->latest(&frame_version_, &X) && X.rows() == X_.rows()) {
    X_ = std::move(X);
    renderer_.set_positions(X_);
  }
}

std::uint64_t Viewer::frames_since_update() const {
  return session_ ? session_->frames_since_send() : 0;
}

void Viewer::draw() {
  renderer_.draw(camera_);
}

Status Viewer::screenshot(const std::string& path) {
  DEFORM_ASSIGN_OR_RETURN(const Image image, renderer_.render_image(camera_));
  return write_png(image, path);
}

Status Viewer::save(const std::string& path) {
  if (!loaded()) return failed_precondition("no mesh loaded");
  return write_mesh_asset_file(*asset_, X_, path);
}

}  // namespace deform::view
