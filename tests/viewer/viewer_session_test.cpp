// deform-view as a person uses it: a scripted session in a real window (Xvfb, Mesa's software
// OpenGL) against a real deformd on loopback, checked from what it leaves behind: the
// screenshots (the mesh is drawn, and its dragged part moved where it was dragged) and the saved
// mesh (the handles met their targets, to the quantization grid). Also the headless mode.
// Screenshots are kept in the build's test-artifacts/viewer folder.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "client/viewer/camera.h"
#include "client/viewer/editor_model.h"
#include "client/viewer/image.h"
#include "client/viewer/renderer.h"
#include "io/mesh_io.h"
#include "mesh/primitives.h"
#include "stream/quantization.h"
#include "support/process.h"
#include "support/temp_dir.h"
#include "support/test_meshes.h"

namespace deform::view {
namespace {

constexpr int kWidth = 320, kHeight = 400;

// A bar standing along +y (the screen's up at the default view), 2 long, centred at the origin.
TriangleMesh standing_bar() {
  TriangleMesh bar = cylinder(16, 24, 0.2, 2.0);
  Eigen::MatrixX3d V(bar.V.rows(), 3);
  // (x, y, z) -> (x, z - 1, -y): a rotation, so the triangles keep their orientation.
  V.col(0) = bar.V.col(0);
  V.col(1) = bar.V.col(2).array() - 1.0;
  V.col(2) = -bar.V.col(1);
  bar.V = V;
  return bar;
}

std::string find_program(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "/usr/bin:/bin";
  std::size_t begin = 0;
  while (begin <= dirs.size()) {
    std::size_t end = dirs.find(':', begin);
    if (end == std::string::npos) end = dirs.size();
    const std::filesystem::path p = std::filesystem::path(dirs.substr(begin, end - begin)) / name;
    if (std::filesystem::exists(p)) return p.string();
    begin = end + 1;
  }
  return "";
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

// Keeps a test's picture for people to look at (CI uploads the folder).
void keep_artifact(const std::string& path, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(DEFORM_TEST_ARTIFACTS_DIR) / "viewer";
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  std::filesystem::copy_file(path, dir / name, std::filesystem::copy_options::overwrite_existing,
                             ec);
}

// Pixels unlike the renderer's background colour.
std::vector<bool> foreground(const Image& image) {
  const Palette palette;
  std::vector<bool> out(static_cast<std::size_t>(image.width) * image.height);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.pixel(x, y);
      bool differs = false;
      for (int c = 0; c < 3; ++c)
        differs |= std::abs(p[c] - static_cast<int>(std::lround(palette.background[c] * 255))) > 2;
      out[static_cast<std::size_t>(y) * image.width + x] = differs;
    }
  return out;
}

double fraction(const std::vector<bool>& mask) {
  return static_cast<double>(std::count(mask.begin(), mask.end(), true)) /
         static_cast<double>(mask.size());
}

// Pixels of the handle colour (orange: red well above green and blue, whatever the shading).
std::vector<bool> handle_pixels(const Image& image) {
  std::vector<bool> out(static_cast<std::size_t>(image.width) * image.height);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.pixel(x, y);
      out[static_cast<std::size_t>(y) * image.width + x] =
          p[0] > 60 && p[0] > p[2] + 50 && p[0] > p[1] + 25;
    }
  return out;
}

// Centroid (x, y) of a mask's pixels; the mask must not be empty.
Eigen::Vector2d centroid(const std::vector<bool>& mask, int width) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double n = 0;
  for (std::size_t i = 0; i < mask.size(); ++i)
    if (mask[i])
      sum += Eigen::Vector2d(static_cast<double>(i % width), static_cast<double>(i / width)), ++n;
  return sum / std::max(n, 1.0);
}

// The pixel rows separating the ring(s) at the bar's end from the next ring, seen by `camera`:
// a box of full width from the image edge to halfway between them selects exactly the vertices
// with y beyond `y_cut`.
double split_row(const Camera& camera, const Eigen::MatrixX3d& V, double y_cut, bool top) {
  double inner = top ? 1e9 : -1e9, outer = top ? -1e9 : 1e9;  // pixel rows
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const double row = camera.project(V.row(v).transpose()).y();
    const bool selected = top ? V(v, 1) > y_cut : V(v, 1) < y_cut;
    if (selected) {
      outer = top ? std::max(outer, row) : std::min(outer, row);
    } else {
      inner = top ? std::min(inner, row) : std::max(inner, row);
    }
  }
  EXPECT_TRUE(top ? outer < inner : outer > inner) << "the end rings overlap the others on screen";
  return 0.5 * (inner + outer);
}

class ViewerSession : public ::testing::Test {
 protected:
  void SetUp() override {
    // Mesa's software rasterizer: the same pixels on every machine, GPU or not.
    setenv("LIBGL_ALWAYS_SOFTWARE", "1", 1);
    unsetenv("DEFORM_TOKEN");  // the token test decides who has one
    // Under AddressSanitizer (scripts/sanitize.sh): Mesa's DRI driver, which libEGL/GLX load
    // and unload, leaves a few allocations that LeakSanitizer can only attribute to an unloaded
    // module, which no suppression can name. The viewer's own code is checked for leaks by
    // deform_viewer_model_tests; the GL client runs here without leak checking (the last
    // occurrence of a flag wins).
    if (const char* asan = std::getenv("ASAN_OPTIONS"))
      setenv("ASAN_OPTIONS", (std::string(asan) + ":detect_leaks=0").c_str(), 1);
    bar_ = standing_bar();
    mesh_path_ = dir_.file("bar.obj");
    ASSERT_TRUE(write_mesh_file(Mesh(bar_), mesh_path_).is_ok());
  }

  testing::TempDir dir_{"deform-view-test"};
  TriangleMesh bar_;
  std::string mesh_path_;
};

TEST_F(ViewerSession, ScriptedDragInAWindowMovesTheHandlesWhereTheyWereDragged) {
  const std::string xvfb = find_program("xvfb-run");
  if (xvfb.empty())
    GTEST_SKIP() << "xvfb-run not installed (package xvfb, scripts/install-deps.sh)";
  // One iteration per frame and refinement soon after: the overlay then counts refinements.
  testing::Deformd deformd({"--refine-delay-ms", "20"});

  // The boxes a person would draw around the bar's two end rings, in the window's pixels.
  const Camera camera = Camera::fit(bounding_box(bar_.V), kWidth, kHeight, {});
  const double cut = 0.9;
  const double top_row = split_row(camera, bar_.V, cut, true);
  const double bottom_row = split_row(camera, bar_.V, -cut, false);
  const double dx = 60, dy = 10;

  char script[2048];
  std::snprintf(script, sizeof script,
                "load %s\n"
                "connect %s\n"
                "method arap\n"
                "option iterations=1\n"
                "select fixed box 0 %.2f %d %d\n"
                "select handle box 0 0 %d %.2f\n"
                "screenshot %s\n"
                "drag %.0f %.0f\n"
                "wait frames 1\n"
                "wait 300\n"
                "screenshot %s\n"
                "save %s\n"
                "save %s\n"
                "screenshot-window %s\n"
                "stats %s\n",
                mesh_path_.c_str(), deformd.address().c_str(), bottom_row, kWidth, kHeight, kWidth,
                top_row, dir_.file("rest.png").c_str(), dx, dy, dir_.file("moved.png").c_str(),
                dir_.file("moved.obj").c_str(), dir_.file("moved.drc").c_str(),
                dir_.file("window.png").c_str(), dir_.file("stats.json").c_str());
  write_text(dir_.file("session.txt"), script);
  std::string output;
  const int code = testing::run_command(
      {xvfb, "-a", "-s", "-screen 0 1024x768x24", testing::binary_path("deform-view"), "--size",
       std::to_string(kWidth) + "x" + std::to_string(kHeight), "--script",
       dir_.file("session.txt")},
      &output, std::chrono::seconds(60));
  ASSERT_EQ(code, 0) << output << "\n" << deformd.log();
  keep_artifact(dir_.file("rest.png"), "session-rest.png");
  keep_artifact(dir_.file("moved.png"), "session-moved.png");
  keep_artifact(dir_.file("window.png"), "session-window.png");

  // The screenshots: the window's size, the bar drawn, its handles in their colour.
  const auto rest = read_png(dir_.file("rest.png"));
  const auto moved = read_png(dir_.file("moved.png"));
  ASSERT_TRUE(rest.is_ok()) << rest.status().to_string();
  ASSERT_TRUE(moved.is_ok()) << moved.status().to_string();
  EXPECT_EQ(rest->width, kWidth);
  EXPECT_EQ(rest->height, kHeight);
  const std::vector<bool> fg_rest = foreground(*rest), fg_moved = foreground(*moved);
  EXPECT_GT(fraction(fg_rest), 0.02);
  EXPECT_LT(fraction(fg_rest), 0.5);
  const std::vector<bool> h_rest = handle_pixels(*rest), h_moved = handle_pixels(*moved);
  ASSERT_GT(fraction(h_rest), 0.001) << "no handle-coloured pixel in the rest screenshot";
  ASSERT_GT(fraction(h_moved), 0.001) << "no handle-coloured pixel after the drag";
  // The handles' picture moved by the drag (perspective and the bend of the nearby surface
  // allow a few pixels).
  const Eigen::Vector2d shift = centroid(h_moved, kWidth) - centroid(h_rest, kWidth);
  EXPECT_NEAR(shift.x(), dx, 6) << "handle pixels moved by (" << shift.transpose() << ")";
  EXPECT_NEAR(shift.y(), dy, 6) << "handle pixels moved by (" << shift.transpose() << ")";
  // What changed: pixels the mesh now covers lie along the drag from those it left.
  std::vector<bool> gained(fg_rest.size()), left(fg_rest.size());
  for (std::size_t i = 0; i < fg_rest.size(); ++i) {
    gained[i] = fg_moved[i] && !fg_rest[i];
    left[i] = fg_rest[i] && !fg_moved[i];
  }
  ASSERT_GT(fraction(gained), 0.0005);
  ASSERT_GT(fraction(left), 0.0005);
  const Eigen::Vector2d change = centroid(gained, kWidth) - centroid(left, kWidth);
  EXPECT_GT(change.normalized().dot(Eigen::Vector2d(dx, dy).normalized()), 0.7)
      << "changed pixels moved by (" << change.transpose() << ")";

  // The whole window: the same size, with the panels drawn over the view.
  const auto window = read_png(dir_.file("window.png"));
  ASSERT_TRUE(window.is_ok()) << window.status().to_string();
  EXPECT_EQ(window->width, kWidth);
  EXPECT_EQ(window->height, kHeight);
  EXPECT_NE(window->rgba, moved->rgba);

  // The overlay's figures: frames arrived, checked, with their costs and the refinements.
  const nlohmann::json stats = nlohmann::json::parse(testing::read_file(dir_.file("stats.json")));
  EXPECT_GE(stats["frames"].get<int>(), 2) << stats.dump();
  EXPECT_GE(stats["refinement_frames"].get<int>(), 1) << stats.dump();
  EXPECT_TRUE(stats["checksum_ok"].get<bool>()) << stats.dump();
  EXPECT_GT(stats["latency_ms"].get<double>(), 0) << stats.dump();
  EXPECT_GT(stats["bytes_per_frame"].get<double>(), 0) << stats.dump();
  EXPECT_GT(stats["iterations"].get<int>(), 0) << stats.dump();
  EXPECT_GT(stats["energy"].get<double>(), 0) << stats.dump();
  EXPECT_EQ(stats["sequence"].get<int>(), 1) << stats.dump();

  // The saved mesh: handles at the targets of the drag, fixed vertices at rest, to the grid.
  EditorModel model(bar_.V);
  model.assign(model.select_box(camera, bar_.V, 0, bottom_row, kWidth, kHeight), Role::Fixed);
  model.assign(model.select_box(camera, bar_.V, 0, 0, kWidth, top_row), Role::Handle);
  // The boxes took exactly the vertices beyond the cuts (the end rings and cap centres).
  std::size_t above = 0, below = 0;
  for (Eigen::Index v = 0; v < bar_.V.rows(); ++v) {
    above += bar_.V(v, 1) > cut;
    below += bar_.V(v, 1) < -cut;
  }
  ASSERT_GT(above, 16u);
  ASSERT_EQ(model.ids(Role::Handle).size(), above);
  ASSERT_EQ(model.ids(Role::Fixed).size(), below);
  model.drag(camera, dx, dy);
  const Eigen::MatrixX3d targets = model.handle_targets();
  const auto saved = read_mesh_file(dir_.file("moved.obj"));
  ASSERT_TRUE(saved.is_ok()) << saved.status().to_string();
  const Eigen::MatrixX3d& X = positions(*saved);
  ASSERT_EQ(X.rows(), bar_.V.rows());
  const double qerr =
      QuantizationGrid::for_bounds(bounding_box(bar_.V), kDefaultQuantization)->max_error() *
      (1 + 1e-9);
  const std::vector<int> handles = model.ids(Role::Handle);
  for (std::size_t k = 0; k < handles.size(); ++k)
    EXPECT_LE((X.row(handles[k]) - targets.row(static_cast<Eigen::Index>(k))).norm(), qerr)
        << "handle vertex " << handles[k];
  for (const int v : model.ids(Role::Fixed))
    EXPECT_LE((X.row(v) - bar_.V.row(v)).norm(), qerr) << "fixed vertex " << v;
  // The free middle moved too (it bent), and the Draco copy holds the same mesh.
  EXPECT_GT((X.row(bar_.V.rows() / 2) - bar_.V.row(bar_.V.rows() / 2)).norm(), 1e-3);
  const auto drc = read_mesh_file(dir_.file("moved.drc"));
  ASSERT_TRUE(drc.is_ok()) << drc.status().to_string();
  EXPECT_EQ(vertex_count(*drc), bar_.vertex_count());
}

TEST_F(ViewerSession, HeadlessScreenshotDrawsTheMeshWithItsHighlights) {
  const std::string out = dir_.file("headless.png");
  std::string output;
  const int code = testing::run_command(
      {testing::binary_path("deform-view"), "--headless", "--screenshot", out, mesh_path_, "--size",
       "200x150", "--highlight", "handle:0-15", "--yaw", "30", "--pitch", "15"},
      &output, std::chrono::seconds(30));
  ASSERT_EQ(code, 0) << output;
  keep_artifact(out, "headless.png");
  const auto image = read_png(out);
  ASSERT_TRUE(image.is_ok()) << image.status().to_string();
  EXPECT_EQ(image->width, 200);
  EXPECT_EQ(image->height, 150);
  const double f = fraction(foreground(*image));
  EXPECT_GT(f, 0.02);
  EXPECT_LT(f, 0.6);
  EXPECT_GT(fraction(handle_pixels(*image)), 0.0005);
}

TEST_F(ViewerSession, HeadlessScriptDrivesLatticePointsOfAFreeFormMethod) {
  // knight-lattice-twist: loading the scenario takes its lattice, its default method and its
  // groups of lattice points; turning the handle points bends the knight.
  DEFORM_REQUIRE_SHARED("scenarios/knight-lattice-twist.json");
  testing::Deformd deformd;
  const std::string scenario = testing::shared_path("scenarios/knight-lattice-twist.json");
  write_text(dir_.file("lattice.txt"),
             "load " + scenario + "\nconnect " + deformd.address() + "\nscreenshot " +
                 dir_.file("rest.png") + "\nrotate 30\nwait frames 1\nscreenshot " +
                 dir_.file("turned.png") + "\nsave " + dir_.file("turned.obj") + "\n");
  std::string output;
  const int code = testing::run_command({testing::binary_path("deform-view"), "--headless",
                                         "--size", "240x240", "--script", dir_.file("lattice.txt")},
                                        &output, std::chrono::seconds(60));
  ASSERT_EQ(code, 0) << output << "\n" << deformd.log();
  keep_artifact(dir_.file("turned.png"), "lattice-turned.png");
  const auto rest = read_png(dir_.file("rest.png"));
  const auto turned = read_png(dir_.file("turned.png"));
  ASSERT_TRUE(rest.is_ok() && turned.is_ok());
  // The handle points are drawn in their colour, and the picture changed.
  EXPECT_GT(fraction(handle_pixels(*rest)), 0.0002);
  EXPECT_NE(rest->rgba, turned->rgba);
  const auto mesh = read_mesh_file(dir_.file("turned.obj"));
  ASSERT_TRUE(mesh.is_ok()) << mesh.status().to_string();
  const auto knight = read_mesh_file(testing::shared_path("meshes/knight.off"));
  ASSERT_TRUE(knight.is_ok());
  ASSERT_EQ(vertex_count(*mesh), vertex_count(*knight));
  const double moved = (positions(*mesh) - positions(*knight)).rowwise().norm().maxCoeff();
  EXPECT_GT(moved, 1e-3 * bounding_box(positions(*knight)).diagonal());
}

TEST_F(ViewerSession, ConnectsWithTheBearerTokenItIsGivenAsDeformctlDoes) {
  // A server that wants a token: refused without it, a whole edit with it (--token, or
  // $DEFORM_TOKEN, as deformctl takes them).
  write_text(dir_.file("tokens"), "viewer-0123456789abcdef viewer\n");
  testing::Deformd deformd({"--tokens", dir_.file("tokens")});
  // The end rings by id ("select ... ids" as a list).
  std::string bottom, top;
  for (int v = 0; v < bar_.vertex_count(); ++v) {
    if (bar_.V(v, 1) < -0.9) bottom += std::to_string(v) + ",";
    if (bar_.V(v, 1) > 0.9) top += std::to_string(v) + ",";
  }
  write_text(dir_.file("edit.txt"), "load " + mesh_path_ + "\nconnect " + deformd.address() +
                                        "\nselect fixed ids " + bottom + "\nselect handle ids " +
                                        top + "\ndrag 20 0\nwait frames 1\nsave " +
                                        dir_.file("out.ply") + "\n");
  const std::vector<std::string> run = {testing::binary_path("deform-view"), "--headless",
                                        "--script", dir_.file("edit.txt")};
  std::string output;
  EXPECT_EQ(testing::run_command(run, &output, std::chrono::seconds(30)), 1) << output;
  EXPECT_NE(output.find("UNAUTHENTICATED"), std::string::npos) << output;
  std::vector<std::string> with_token = run;
  with_token.insert(with_token.end(), {"--token", "viewer-0123456789abcdef"});
  ASSERT_EQ(testing::run_command(with_token, &output, std::chrono::seconds(30)), 0)
      << output << "\n"
      << deformd.log();
  const auto saved = read_mesh_file(dir_.file("out.ply"));
  ASSERT_TRUE(saved.is_ok()) << saved.status().to_string();
  ASSERT_EQ(vertex_count(*saved), bar_.vertex_count());
  // The fixed ring stayed, the handle ring moved.
  for (int v = 0; v < bar_.vertex_count(); ++v) {
    const double moved = (positions(*saved).row(v) - bar_.V.row(v)).norm();
    if (bar_.V(v, 1) < -0.9) {
      EXPECT_LT(moved, 1e-3) << "fixed vertex " << v;
    } else if (bar_.V(v, 1) > 0.9) {
      EXPECT_GT(moved, 1e-2) << "handle vertex " << v;
    }
  }
}

TEST_F(ViewerSession, AFailingScriptLineFailsTheRunNamingTheLine) {
  write_text(dir_.file("bad.txt"), "load " + mesh_path_ + "\ndrag 10 0\n");
  std::string output;
  const int code = testing::run_command(
      {testing::binary_path("deform-view"), "--headless", "--script", dir_.file("bad.txt")},
      &output, std::chrono::seconds(30));
  EXPECT_EQ(code, 1) << output;
  EXPECT_NE(output.find("script line 2"), std::string::npos) << output;
  EXPECT_NE(output.find("not connected"), std::string::npos) << output;
}

}  // namespace
}  // namespace deform::view
