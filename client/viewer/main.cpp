// deform-view: the interactive remote editor of deformd (GLFW window, OpenGL 3.3, Dear ImGui),
// its scripted sessions (--script) and headless screenshots (--headless --screenshot).
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "client/viewer/gl.h"
#include "client/viewer/headless_context.h"
#include "client/viewer/script_runner.h"
#include "client/viewer/viewer.h"
#include "io/mesh_io.h"

namespace {

using namespace deform;
using namespace deform::view;

struct Args {
  client::ConnectOptions connect;
  double timeout_s = 120;
  std::string mesh;  // a mesh file or a scenario
  std::string script;
  bool headless = false;
  bool connect_at_start = false;
  std::string screenshot;
  std::string size = "800x600";
  int width = 800, height = 600;
  double yaw = 0, pitch = 0;
  std::string method;
  std::vector<std::string> highlights;  // fixed:IDS, handle:IDS
  std::string groups_from;              // a scenario whose groups to highlight
  std::string fit;                      // a mesh whose bounds frame the camera
};

int fail(const std::string& message) {
  std::fprintf(stderr, "deform-view: error: %s\n", message.c_str());
  return 1;
}

// Highlights for a headless picture: NAME:IDS pairs and a scenario's groups.
Status apply_highlights(const Args& args, Viewer& viewer) {
  for (const std::string& h : args.highlights) {
    const auto colon = h.find(':');
    const std::string role = h.substr(0, colon);
    if (colon == std::string::npos || (role != "fixed" && role != "handle"))
      return invalid_argument("--highlight '" + h + "' is not fixed:IDS or handle:IDS");
    DEFORM_ASSIGN_OR_RETURN(const auto ids, client::parse_id_list(h.substr(colon + 1)));
    viewer.select_ids(role == "fixed" ? Role::Fixed : Role::Handle,
                      std::vector<int>(ids.begin(), ids.end()));
  }
  if (!args.groups_from.empty()) {
    DEFORM_ASSIGN_OR_RETURN(const Scenario s, load_scenario(args.groups_from));
    for (const VertexGroup& g : s.groups)
      viewer.select_ids(g.role == GroupRole::Fixed ? Role::Fixed : Role::Handle, g.vertices);
  }
  return Status::ok();
}

// Without a display: a picture of a mesh, or a whole script (waits as sleeps).
int run_headless(const Args& args) {
  auto context = HeadlessContext::create();
  if (!context.is_ok()) return fail(context.status().to_string());
  auto renderer = Renderer::create();
  if (!renderer.is_ok()) return fail(renderer.status().to_string());
  Viewer viewer(**renderer, args.width, args.height);
  viewer.set_view(args.yaw, args.pitch);
  if (!args.script.empty()) {
    auto commands = load_script(args.script);
    if (!commands.is_ok()) return fail(commands.status().to_string());
    ScriptRunner runner(std::move(*commands), viewer, args.connect);
    while (runner.step() == ScriptRunner::State::Running) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      viewer.update();
    }
    if (runner.state() == ScriptRunner::State::Failed) return fail(runner.error());
    return 0;
  }
  if (args.mesh.empty() || args.screenshot.empty())
    return fail("--headless needs --script FILE, or a MESH and --screenshot OUT.png");
  if (Status s = viewer.load(args.mesh); !s.is_ok()) return fail(s.to_string());
  if (Status s = apply_highlights(args, viewer); !s.is_ok()) return fail(s.to_string());
  if (!args.fit.empty()) {
    auto other = read_mesh_file(args.fit);
    if (!other.is_ok()) return fail(other.status().to_string());
    viewer.fit_to(bounding_box(positions(*other)));
  }
  if (Status s = viewer.screenshot(args.screenshot); !s.is_ok()) return fail(s.to_string());
  std::printf("%s: %dx%d, %d vertices\n", args.screenshot.c_str(), args.width, args.height,
              viewer.vertex_count());
  return 0;
}

// ---------------------------------------------------------------------------------------------
// The window.

enum class Tool { Orbit, BoxFixed, BoxHandle, BrushFixed, BrushHandle, BrushFree, Drag };

struct UiState {
  Tool tool = Tool::Orbit;
  float brush_radius = 20;
  char mesh_path[512] = "";
  char save_path[512] = "result.obj";
  char screenshot_path[512] = "screenshot.png";
  char address[256] = "";
  char token[256] = "";
  char tls_ca[512] = "";
  int iterations = 0;
  std::string message;   // the newest error or confirmation
  bool pressed = false;  // a mouse drag in the 3-D view is going on
  double press_x = 0, press_y = 0, last_x = 0, last_y = 0;
  int button = 0;
  bool on_handle = false;  // Drag tool: the press picked a handle (else the drag orbits)
  std::string shown_address, shown_mesh;  // what the text fields were last synced from
};

// Fields follow what happened outside them (a script's load or connect).
void sync_fields(const Viewer& viewer, UiState& ui) {
  if (viewer.address() != ui.shown_address) {
    ui.shown_address = viewer.address();
    if (!ui.shown_address.empty())
      std::snprintf(ui.address, sizeof ui.address, "%s", ui.shown_address.c_str());
  }
  if (viewer.mesh_path() != ui.shown_mesh) {
    ui.shown_mesh = viewer.mesh_path();
    std::snprintf(ui.mesh_path, sizeof ui.mesh_path, "%s", ui.shown_mesh.c_str());
  }
}

void report(UiState& ui, const Status& s, const std::string& ok_message) {
  ui.message = s.is_ok() ? ok_message : s.to_string();
}

void connection_panel(const Args& args, Viewer& viewer, UiState& ui) {
  if (!ImGui::CollapsingHeader("Server", ImGuiTreeNodeFlags_DefaultOpen)) return;
  ImGui::InputText("address", ui.address, sizeof ui.address);
  ImGui::InputText("token", ui.token, sizeof ui.token, ImGuiInputTextFlags_Password);
  ImGui::InputText("TLS CA", ui.tls_ca, sizeof ui.tls_ca);
  if (ImGui::Button(viewer.connected() ? "Reconnect" : "Connect")) {
    client::ConnectOptions o = args.connect;
    o.address = ui.address;
    o.token = ui.token;
    o.tls_ca = ui.tls_ca;
    report(ui, viewer.connect(o), std::string("connected to ") + ui.address);
  }
}

void mesh_panel(Viewer& viewer, UiState& ui) {
  if (!ImGui::CollapsingHeader("Mesh", ImGuiTreeNodeFlags_DefaultOpen)) return;
  ImGui::InputText("file", ui.mesh_path, sizeof ui.mesh_path);
  if (ImGui::Button("Open")) report(ui, viewer.load(ui.mesh_path), "loaded");
  if (viewer.loaded()) ImGui::Text("%d vertices", viewer.vertex_count());
  ImGui::InputText("save as", ui.save_path, sizeof ui.save_path);
  if (ImGui::Button("Save (.obj .ply .drc)"))
    report(ui, viewer.save(ui.save_path), std::string("saved ") + ui.save_path);
  ImGui::InputText("png", ui.screenshot_path, sizeof ui.screenshot_path);
  if (ImGui::Button("Screenshot"))
    report(ui, viewer.screenshot(ui.screenshot_path), std::string("wrote ") + ui.screenshot_path);
}

void method_panel(Viewer& viewer, UiState& ui) {
  if (!ImGui::CollapsingHeader("Method", ImGuiTreeNodeFlags_DefaultOpen)) return;
  if (!viewer.connected()) {
    ImGui::TextDisabled("connect to list the server's methods");
    return;
  }
  if (ImGui::BeginCombo("method", viewer.method().c_str())) {
    for (const v1::Method& m : viewer.methods().methods()) {
      if (ImGui::Selectable(m.name().c_str(), m.name() == viewer.method()))
        report(ui, viewer.set_method(m.name()), "method " + m.name());
      if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", m.description().c_str());
    }
    ImGui::EndCombo();
  }
  // Options as text, as ListMethods gives their defaults; sent with the next session.
  for (const v1::Method& m : viewer.methods().methods()) {
    if (m.name() != viewer.method()) continue;
    for (const v1::MethodOption& o : m.options()) {
      auto it = viewer.options().find(o.name());
      char value[128];
      std::snprintf(value, sizeof value, "%s",
                    it == viewer.options().end() ? o.default_value().c_str() : it->second.c_str());
      if (ImGui::InputText(o.name().c_str(), value, sizeof value))
        viewer.set_option(o.name(), value);
      if (ImGui::IsItemHovered())
        ImGui::SetTooltip("%s (%s)", o.description().c_str(), o.type().c_str());
    }
  }
  if (ImGui::InputInt("iterations/frame", &ui.iterations)) viewer.set_iterations(ui.iterations);
  if (ImGui::Button("Start session")) report(ui, viewer.start_session(), "session started");
}

void tools_panel(Viewer& viewer, UiState& ui) {
  if (!ImGui::CollapsingHeader("Tools", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const char* names[] = {"orbit",
                         "box: fixed",
                         "box: handle",
                         "brush: fixed",
                         "brush: handle",
                         "brush: free",
                         "drag handles (LMB on one moves, RMB turns)"};
  for (int i = 0; i < 7; ++i)
    if (ImGui::RadioButton(names[i], ui.tool == static_cast<Tool>(i)))
      ui.tool = static_cast<Tool>(i);
  ImGui::SliderFloat("brush px", &ui.brush_radius, 2, 100);
  ImGui::Text("%s: %zu fixed, %zu handles", viewer.uses_controls() ? "control points" : "vertices",
              viewer.model().ids(Role::Fixed).size(), viewer.model().ids(Role::Handle).size());
  if (ImGui::Button("Clear fixed")) viewer.clear(Role::Fixed);
  ImGui::SameLine();
  if (ImGui::Button("Clear handles")) viewer.clear(Role::Handle);
}

void stats_overlay(Viewer& viewer) {
  ImGui::SetNextWindowPos(ImVec2(ImGui::GetIO().DisplaySize.x - 10, 10), ImGuiCond_Always,
                          ImVec2(1, 0));
  ImGui::SetNextWindowBgAlpha(0.5f);
  ImGui::Begin("stats", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                   ImGuiWindowFlags_NoFocusOnAppearing | ImGuiWindowFlags_NoNav);
  if (RemoteSession* s = viewer.session(); s && s->has_session()) {
    const StreamStats st = s->stats();
    ImGui::Text("latency    %8.1f ms", st.latency_ms);
    ImGui::Text("frames/s   %8.1f", st.fps);
    ImGui::Text("bytes/frame %7.0f", st.bytes_per_frame);
    ImGui::Text("iterations %8d", st.iterations);
    ImGui::Text("energy     %8.3g%s", st.energy, st.converged ? " (converged)" : "");
    ImGui::Text("frames %llu, refinement %llu%s", static_cast<unsigned long long>(st.frames),
                static_cast<unsigned long long>(st.refinement_frames),
                st.refinement ? " (refining)" : "");
    if (!st.checksum_ok) ImGui::TextColored(ImVec4(1, 0.3f, 0.3f, 1), "checksum mismatch");
    const std::string err = s->stream_error();
    if (!err.empty()) ImGui::TextColored(ImVec4(1, 0.3f, 0.3f, 1), "%s", err.c_str());
  } else {
    ImGui::TextDisabled("no session");
  }
  ImGui::End();
}

// Mouse actions in the 3-D view (not over a panel), in framebuffer pixels.
void handle_mouse(GLFWwindow* window, Viewer& viewer, UiState& ui, double scale) {
  const ImGuiIO& io = ImGui::GetIO();
  double x = 0, y = 0;
  glfwGetCursorPos(window, &x, &y);
  x *= scale, y *= scale;
  const bool left = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
  const bool right = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
  if (!ui.pressed) {
    if ((left || right) && !io.WantCaptureMouse) {
      ui.pressed = true;
      ui.button = left ? 0 : 1;
      ui.press_x = ui.last_x = x;
      ui.press_y = ui.last_y = y;
      // Grab the handles by pressing on one of them (the nearest point within 12 pixels).
      const int id = viewer.model().pick(viewer.camera(), viewer.points(), x, y, 12);
      ui.on_handle = id >= 0 && viewer.model().role(id) == Role::Handle;
    }
    return;
  }
  const bool held = ui.button == 0 ? left : right;
  const double dx = x - ui.last_x, dy = y - ui.last_y;
  const bool is_box = ui.tool == Tool::BoxFixed || ui.tool == Tool::BoxHandle;
  if (is_box) {
    ImGui::GetForegroundDrawList()->AddRect(
        ImVec2(static_cast<float>(ui.press_x / scale), static_cast<float>(ui.press_y / scale)),
        ImVec2(static_cast<float>(x / scale), static_cast<float>(y / scale)),
        IM_COL32(255, 255, 255, 200));
  }
  switch (ui.tool) {
    case Tool::Orbit:
      if (dx != 0 || dy != 0) viewer.set_view(viewer.yaw() - 0.4 * dx, viewer.pitch() + 0.4 * dy);
      break;
    case Tool::BrushFixed: viewer.select_brush(Role::Fixed, x, y, ui.brush_radius); break;
    case Tool::BrushHandle: viewer.select_brush(Role::Handle, x, y, ui.brush_radius); break;
    case Tool::BrushFree: viewer.select_brush(Role::Free, x, y, ui.brush_radius); break;
    case Tool::Drag:
      if (dx == 0 && dy == 0) break;
      // One update per drawn frame at most: the newest target wins on the server anyway.
      if (ui.button == 1) {
        report(ui, viewer.rotate(-0.5 * dx), ui.message);
      } else if (ui.on_handle) {
        report(ui, viewer.drag(dx, dy), ui.message);
      } else {
        viewer.set_view(viewer.yaw() - 0.4 * dx, viewer.pitch() + 0.4 * dy);
      }
      break;
    default: break;
  }
  ui.last_x = x, ui.last_y = y;
  if (!held) {
    ui.pressed = false;
    if (is_box)
      viewer.select_box(ui.tool == Tool::BoxFixed ? Role::Fixed : Role::Handle, ui.press_x,
                        ui.press_y, x, y);
  }
}

int run_window(const Args& args) {
  glfwSetErrorCallback([](int code, const char* what) {
    std::fprintf(stderr, "deform-view: GLFW %d: %s\n", code, what);
  });
  if (!glfwInit()) return fail("cannot open a window (no display?); try --headless");
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  GLFWwindow* window = glfwCreateWindow(args.width, args.height, "deform-view", nullptr, nullptr);
  if (!window) {
    glfwTerminate();
    return fail("cannot create an OpenGL 3.3 core window");
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(1);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini left in the working directory
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");

  int code = 0;
  {
    auto renderer = Renderer::create();
    if (!renderer.is_ok()) return fail(renderer.status().to_string());
    int fb_w = 0, fb_h = 0;
    glfwGetFramebufferSize(window, &fb_w, &fb_h);
    Viewer viewer(**renderer, fb_w, fb_h);
    viewer.set_view(args.yaw, args.pitch);
    UiState ui;
    std::snprintf(ui.address, sizeof ui.address, "%s", args.connect.address.c_str());
    std::snprintf(ui.token, sizeof ui.token, "%s", args.connect.token.c_str());
    std::snprintf(ui.tls_ca, sizeof ui.tls_ca, "%s", args.connect.tls_ca.c_str());
    std::snprintf(ui.mesh_path, sizeof ui.mesh_path, "%s", args.mesh.c_str());
    if (!args.mesh.empty()) report(ui, viewer.load(args.mesh), "loaded " + args.mesh);
    if (args.connect_at_start) report(ui, viewer.connect(args.connect), "connected");
    if (!args.method.empty() && viewer.connected())
      report(ui, viewer.set_method(args.method), "method " + args.method);

    std::unique_ptr<ScriptRunner> runner;
    std::string pending_capture;  // screenshot-window PATH of the frame being drawn
    if (!args.script.empty()) {
      auto commands = load_script(args.script);
      if (!commands.is_ok()) {
        code = fail(commands.status().to_string());
        glfwSetWindowShouldClose(window, GLFW_TRUE);
      } else {
        runner = std::make_unique<ScriptRunner>(std::move(*commands), viewer, args.connect);
        // Asked for during a step; taken from the back buffer once that frame is drawn.
        runner->set_window_capture([&pending_capture](const std::string& path) {
          pending_capture = path;
          return Status::ok();
        });
      }
    }
    while (!glfwWindowShouldClose(window)) {
      glfwPollEvents();
      glfwGetFramebufferSize(window, &fb_w, &fb_h);
      int win_w = 0, win_h = 0;
      glfwGetWindowSize(window, &win_w, &win_h);
      viewer.resize(fb_w, fb_h);
      viewer.update();
      if (runner && runner->state() == ScriptRunner::State::Running) {
        const ScriptRunner::State st = runner->step();
        if (st == ScriptRunner::State::Failed) code = fail(runner->error());
        // The window closes after this frame is drawn (and captured, when asked).
        if (st != ScriptRunner::State::Running) glfwSetWindowShouldClose(window, GLFW_TRUE);
      }
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
      ImGui::SetNextWindowSize(ImVec2(330, 0), ImGuiCond_FirstUseEver);
      ImGui::Begin("deform-view");
      sync_fields(viewer, ui);
      connection_panel(args, viewer, ui);
      mesh_panel(viewer, ui);
      method_panel(viewer, ui);
      tools_panel(viewer, ui);
      if (!ui.message.empty()) ImGui::TextWrapped("%s", ui.message.c_str());
      ImGui::End();
      stats_overlay(viewer);
      handle_mouse(window, viewer, ui, win_w > 0 ? static_cast<double>(fb_w) / win_w : 1.0);
      ImGui::Render();
      viewer.draw();
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
      if (!pending_capture.empty()) {
        const Status st = write_png(read_pixels(fb_w, fb_h), pending_capture);
        if (!st.is_ok()) code = fail(st.to_string()), glfwSetWindowShouldClose(window, GLFW_TRUE);
        pending_capture.clear();
      }
      glfwSwapBuffers(window);
    }
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "deform-view: interactive editor of deformd sessions, scripted sessions and "
      "headless screenshots"};
  Args args;
  app.add_option("mesh", args.mesh, "mesh file (.obj .off .ply .stl .mesh .drc) or scenario .json");
  app.add_option("--server", args.connect.address, "server address HOST:PORT")
      ->capture_default_str();
  app.add_option("--timeout", args.timeout_s, "deadline of unary calls, seconds")
      ->capture_default_str();
  if (const char* t = std::getenv("DEFORM_TOKEN")) args.connect.token = t;
  app.add_option("--token", args.connect.token, "bearer token (default: $DEFORM_TOKEN)");
  app.add_option("--tls-ca", args.connect.tls_ca,
                 "PEM CA of the server's certificate: connect with TLS")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-cert", args.connect.tls_cert, "PEM client certificate (mutual TLS)")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-key", args.connect.tls_key, "PEM key of --tls-cert")
      ->check(CLI::ExistingFile);
  app.add_option("--tls-server-name", args.connect.tls_server_name,
                 "name to check in the server's certificate");
  app.add_flag("--connect", args.connect_at_start, "connect to --server at start");
  app.add_option("--method", args.method, "method to select once connected");
  app.add_option("--script", args.script, "run a scripted session (client/viewer/README.md)")
      ->check(CLI::ExistingFile);
  app.add_flag("--headless", args.headless, "no window: offscreen rendering (EGL, Mesa)");
  app.add_option("--screenshot", args.screenshot, "headless: write the mesh's picture to this PNG");
  app.add_option("--size", args.size, "view size WxH in pixels")->capture_default_str();
  app.add_option("--yaw", args.yaw, "camera orbit about the up (y) axis, degrees");
  app.add_option("--pitch", args.pitch, "camera elevation, degrees");
  app.add_option("--highlight", args.highlights, "headless: fixed:IDS or handle:IDS (repeatable)");
  app.add_option("--groups-from", args.groups_from,
                 "headless: highlight the groups of this scenario")
      ->check(CLI::ExistingFile);
  app.add_option("--fit", args.fit,
                 "headless: frame the camera on this mesh's bounds (the rest pose of a pair)")
      ->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);
  args.connect.timeout = std::chrono::milliseconds(static_cast<long>(args.timeout_s * 1000));
  if (std::sscanf(args.size.c_str(), "%dx%d", &args.width, &args.height) != 2 || args.width <= 0 ||
      args.height <= 0 || args.width > 8192 || args.height > 8192)
    return fail("--size '" + args.size + "' is not WxH (1 to 8192 each)");
  return args.headless ? run_headless(args) : run_window(args);
}
