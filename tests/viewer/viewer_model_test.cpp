// deform-view's parts that need neither GL nor a server: the camera's projection, the editor
// model's selection, drags and rotations, the script parser and PNG files.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "client/client.h"
#include "client/viewer/camera.h"
#include "client/viewer/editor_model.h"
#include "client/viewer/image.h"
#include "client/viewer/script.h"
#include "mesh/primitives.h"
#include "support/temp_dir.h"

namespace deform::view {
namespace {

Camera camera_of(const Eigen::MatrixX3d& V, double yaw = 0, double pitch = 0) {
  CameraOptions o;
  o.yaw_deg = yaw;
  o.pitch_deg = pitch;
  return Camera::fit(bounding_box(V), 400, 300, o);
}

TEST(ViewerCamera, ProjectsTheBoxCentreToTheImageCentreAndUnprojectsBack) {
  const TriangleMesh m = icosphere(2);
  for (double yaw : {0.0, 35.0, -120.0}) {
    const Camera c = camera_of(m.V, yaw, 20);
    const Eigen::Vector3d p = c.project(Eigen::Vector3d::Zero());
    EXPECT_NEAR(p.x(), 200, 1e-9) << "yaw " << yaw;
    EXPECT_NEAR(p.y(), 150, 1e-9) << "yaw " << yaw;
    for (int v = 0; v < m.vertex_count(); v += 7) {
      const Eigen::Vector3d q = c.project(m.V.row(v).transpose());
      // The whole mesh is in the image and in the depth range.
      EXPECT_GT(q.x(), 0);
      EXPECT_LT(q.x(), 400);
      EXPECT_GT(q.y(), 0);
      EXPECT_LT(q.y(), 300);
      EXPECT_LT(std::abs(q.z()), 1);
      EXPECT_LT((c.unproject(q.x(), q.y(), q.z()) - m.V.row(v).transpose()).norm(), 1e-6);
    }
  }
}

TEST(ViewerCamera, ScreenAxesFollowTheConvention) {
  // From +z: world +x is to the right, world +y is up (smaller pixel y).
  const TriangleMesh m = cube_surface();
  const Camera c = camera_of(m.V);
  const Eigen::Vector3d o = c.project(Eigen::Vector3d::Zero());
  EXPECT_GT(c.project(Eigen::Vector3d(0.1, 0, 0)).x(), o.x());
  EXPECT_LT(c.project(Eigen::Vector3d(0, 0.1, 0)).y(), o.y());
  EXPECT_NEAR(c.toward_eye().z(), 1, 1e-12);
}

TEST(EditorModel, BoxAndBrushSelectWhatProjectsInside) {
  const TriangleMesh m = grid(10, 10, 2.0, 2.0);  // z = 0, facing the camera
  const Camera c = camera_of(m.V);
  EditorModel model(m.V);
  const std::vector<int> all = model.select_box(c, m.V, 0, 0, 400, 300);
  EXPECT_EQ(static_cast<int>(all.size()), m.vertex_count());
  // Corners in either order give the same box.
  const Eigen::Vector3d p = c.project(m.V.row(0).transpose());
  const auto a = model.select_box(c, m.V, p.x() - 1, p.y() - 1, p.x() + 1, p.y() + 1);
  const auto b = model.select_box(c, m.V, p.x() + 1, p.y() + 1, p.x() - 1, p.y() - 1);
  EXPECT_EQ(a, std::vector<int>{0});
  EXPECT_EQ(a, b);
  EXPECT_EQ(model.select_brush(c, m.V, p.x(), p.y(), 1.0), std::vector<int>{0});
  EXPECT_EQ(model.pick(c, m.V, p.x() + 0.5, p.y(), 3.0), 0);
  EXPECT_EQ(model.pick(c, m.V, -50, -50, 3.0), -1);
}

TEST(EditorModel, RolesAreExclusiveAndNewHandlesStartAtRest) {
  const TriangleMesh m = grid(4, 4);
  const Camera c = camera_of(m.V);
  EditorModel model(m.V);
  EXPECT_TRUE(model.assign({0, 1, 2}, Role::Fixed));
  EXPECT_TRUE(model.assign({2, 3}, Role::Handle));
  EXPECT_EQ(model.ids(Role::Fixed), (std::vector<int>{0, 1}));
  EXPECT_EQ(model.ids(Role::Handle), (std::vector<int>{2, 3}));
  const std::uint64_t version = model.groups_version();
  EXPECT_FALSE(model.assign({2, 3, -1, 999}, Role::Handle));  // nothing changes
  EXPECT_EQ(model.groups_version(), version);
  model.drag(c, 10, 0);
  EXPECT_FALSE(model.transform().isIdentity());
  EXPECT_TRUE(model.assign({4}, Role::Handle));
  EXPECT_TRUE(model.transform().isIdentity());
  EXPECT_TRUE(model.clear(Role::Fixed));
  EXPECT_TRUE(model.ids(Role::Fixed).empty());
  // All at once (a scenario's selection), refused when the count is wrong.
  std::vector<Role> roles(static_cast<std::size_t>(model.point_count()), Role::Free);
  roles[5] = Role::Fixed;
  roles[6] = Role::Handle;
  EXPECT_TRUE(model.assign_all(roles));
  EXPECT_EQ(model.ids(Role::Fixed), std::vector<int>{5});
  EXPECT_EQ(model.ids(Role::Handle), std::vector<int>{6});
  EXPECT_FALSE(model.assign_all({Role::Fixed}));
  EXPECT_EQ(model.ids(Role::Fixed), std::vector<int>{5});
}

TEST(EditorModel, DragMovesTheHandleCentroidByThePixelsDragged) {
  const TriangleMesh m = icosphere(2);
  for (double yaw : {0.0, 60.0}) {
    const Camera c = camera_of(m.V, yaw, -15);
    EditorModel model(m.V);
    std::vector<int> top;
    for (int v = 0; v < m.vertex_count(); ++v)
      if (m.V(v, 1) > 0.6) top.push_back(v);
    model.assign(top, Role::Handle);
    const Eigen::Vector3d before = c.project(model.handle_centroid());
    model.drag(c, 25, -40);
    model.drag(c, 5, 10);
    const Eigen::Vector3d after = c.project(model.handle_centroid());
    EXPECT_NEAR(after.x() - before.x(), 30, 1e-6) << "yaw " << yaw;
    EXPECT_NEAR(after.y() - before.y(), -30, 1e-6) << "yaw " << yaw;
    EXPECT_NEAR(after.z(), before.z(), 1e-9);  // in the view plane
    // A translation: the targets are the rest positions plus one vector.
    const Eigen::MatrixX3d T = model.handle_targets();
    const Eigen::RowVector3d d = T.row(0) - m.V.row(top[0]);
    for (std::size_t k = 0; k < top.size(); ++k)
      EXPECT_LT((T.row(static_cast<Eigen::Index>(k)) - m.V.row(top[k]) - d).norm(), 1e-12);
  }
}

TEST(EditorModel, RotateTurnsAboutTheCentroidCounterClockwiseOnScreen) {
  const TriangleMesh m = grid(6, 6);
  const Camera c = camera_of(m.V);
  EditorModel model(m.V);
  model.assign({0, 1, 2, 6, 7, 8}, Role::Handle);
  model.drag(c, 40, 0);
  const Eigen::Vector3d centroid = model.handle_centroid();
  const Eigen::Vector3d p0 = c.project(model.handle_targets().row(0).transpose());
  model.rotate(c, 90);
  EXPECT_LT((model.handle_centroid() - centroid).norm(), 1e-12);
  // Rigid: distances between targets are kept.
  const Eigen::MatrixX3d T = model.handle_targets();
  EXPECT_NEAR((T.row(0) - T.row(5)).norm(), (m.V.row(0) - m.V.row(8)).norm(), 1e-12);
  // Counter-clockwise on the screen (y down): a point's angle about the centre decreases in
  // pixel coordinates.
  const Eigen::Vector3d pc = c.project(centroid);
  const Eigen::Vector3d p1 = c.project(T.row(0).transpose());
  const double a0 = std::atan2(p0.y() - pc.y(), p0.x() - pc.x());
  const double a1 = std::atan2(p1.y() - pc.y(), p1.x() - pc.x());
  double turn = (a1 - a0) * 180 / M_PI;
  while (turn < -180) turn += 360;
  while (turn > 180) turn -= 360;
  EXPECT_NEAR(turn, -90, 1.0);
}

TEST(ViewerScript, ParsesEveryCommand) {
  const auto script = parse_script(R"(# a session
load mesh.obj
connect 127.0.0.1:50051
method arap
option iterations=3
view 30 -10
select fixed box 0 280 400 300
select handle brush 200 20 15   # trailing comment
select handle ids 1,2,10-12
clear fixed
drag 10 -20
rotate 45
wait 250
wait frames 2
screenshot out.png
screenshot-window window.png
save out.ply
stats stats.json
quit
)");
  ASSERT_TRUE(script.is_ok()) << script.status().to_string();
  using Kind = ScriptCommand::Kind;
  const std::vector<Kind> kinds = {
      Kind::Load,      Kind::Connect,     Kind::Method,     Kind::Option,     Kind::View,
      Kind::SelectBox, Kind::SelectBrush, Kind::SelectIds,  Kind::Clear,      Kind::Drag,
      Kind::Rotate,    Kind::WaitMs,      Kind::WaitFrames, Kind::Screenshot, Kind::WindowShot,
      Kind::Save,      Kind::Stats,       Kind::Quit};
  ASSERT_EQ(script->size(), kinds.size());
  for (std::size_t k = 0; k < kinds.size(); ++k) EXPECT_EQ((*script)[k].kind, kinds[k]) << k;
  EXPECT_EQ((*script)[0].line, 2);
  EXPECT_EQ((*script)[0].arg, "mesh.obj");
  EXPECT_EQ((*script)[5].role, Role::Fixed);
  EXPECT_EQ((*script)[5].v[1], 280);
  EXPECT_EQ((*script)[7].ids, (std::vector<int>{1, 2, 10, 11, 12}));
  EXPECT_EQ((*script)[9].v[1], -20);
  EXPECT_EQ((*script)[12].v[0], 2);
}

TEST(ViewerScript, RefusesBadLinesNamingThem) {
  for (const char* bad :
       {"jump 1", "select handle box 1 2 3", "select middle box 1 2 3 4", "drag 1", "drag x 2",
        "wait -5", "select fixed ids 5-2", "select fixed brush 1 2 0", "option noequals", "load"}) {
    const auto s = parse_script(std::string("load a.obj\n") + bad + "\n");
    ASSERT_FALSE(s.is_ok()) << bad;
    EXPECT_NE(s.status().message().find("line 2"), std::string::npos) << s.status().message();
  }
}

TEST(ViewerIds, ParsesListsAndRanges) {
  const auto ids = client::parse_id_list("3,1-2,,7");
  ASSERT_TRUE(ids.is_ok());
  EXPECT_EQ(*ids, (std::vector<std::uint32_t>{3, 1, 2, 7}));
  EXPECT_FALSE(client::parse_id_list("1,a").is_ok());
  EXPECT_FALSE(client::parse_id_list("4-").is_ok());
  EXPECT_FALSE(client::parse_id_list("-3").is_ok());
}

TEST(ViewerPng, RoundTripsPixels) {
  testing::TempDir dir("deform-view-png");
  Image image;
  image.width = 5;
  image.height = 3;
  image.rgba.resize(5 * 3 * 4);
  for (std::size_t i = 0; i < image.rgba.size(); ++i)
    image.rgba[i] = (i % 4 == 3) ? 255 : static_cast<std::uint8_t>(i * 7);
  ASSERT_TRUE(write_png(image, dir.file("a.png")).is_ok());
  const auto back = read_png(dir.file("a.png"));
  ASSERT_TRUE(back.is_ok()) << back.status().to_string();
  EXPECT_EQ(back->width, 5);
  EXPECT_EQ(back->height, 3);
  EXPECT_EQ(back->rgba, image.rgba);
  EXPECT_FALSE(read_png(dir.file("missing.png")).is_ok());
  Image wrong = image;
  wrong.rgba.pop_back();
  EXPECT_FALSE(write_png(wrong, dir.file("b.png")).is_ok());
}

}  // namespace
}  // namespace deform::view
