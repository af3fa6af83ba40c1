#include "client/viewer/renderer.h"

#include <string>

#include "client/viewer/gl.h"
#include "mesh/mesh.h"

namespace deform::view {
namespace {

constexpr const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 2) in vec3 color;
uniform mat4 mvp;
uniform mat4 view;
out vec3 view_normal;
out vec3 view_position;
out vec3 vertex_color;
void main() {
  gl_Position = mvp * vec4(position, 1.0);
  view_normal = mat3(view) * normal;
  view_position = (view * vec4(position, 1.0)).xyz;
  vertex_color = color;
  gl_PointSize = 7.0;
}
)";

// A head light (at the eye): Lambert plus a little Blinn-Phong, lit from both sides so that
// open meshes and inverted triangles still read.
constexpr const char* kFragmentShader = R"(#version 330 core
in vec3 view_normal;
in vec3 view_position;
in vec3 vertex_color;
uniform int lit;
out vec4 out_color;
void main() {
  if (lit == 0) { out_color = vec4(vertex_color, 1.0); return; }
  vec3 n = normalize(view_normal);
  vec3 to_eye = normalize(-view_position);
  if (dot(n, to_eye) < 0.0) n = -n;
  float diffuse = max(dot(n, to_eye), 0.0);
  float specular = pow(max(dot(n, to_eye), 0.0), 40.0);
  vec3 c = vertex_color * (0.22 + 0.78 * diffuse) + vec3(0.12 * specular);
  out_color = vec4(min(c, vec3(1.0)), 1.0);
}
)";

Result<unsigned> compile(GLenum type, const char* source) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetShaderInfoLog(s, sizeof log - 1, nullptr, log);
    glDeleteShader(s);
    return internal_error(std::string("shader compilation failed: ") + log);
  }
  return s;
}

void upload(GLuint buffer, const std::vector<float>& data) {
  glBindBuffer(GL_ARRAY_BUFFER, buffer);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data(),
               GL_DYNAMIC_DRAW);
}

std::vector<float> to_floats(const Eigen::MatrixX3d& M) {
  std::vector<float> out(static_cast<std::size_t>(M.size()));
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (int c = 0; c < 3; ++c) out[3 * i + c] = static_cast<float>(M(i, c));
  return out;
}

const std::array<float, 3>& role_color(const Palette& p, Role r, const std::array<float, 3>& free) {
  return r == Role::Fixed ? p.fixed : r == Role::Handle ? p.handle : free;
}

std::vector<float> colors_of(const Palette& p, const std::vector<Role>& roles, std::size_t count,
                             const std::array<float, 3>& free) {
  std::vector<float> out(3 * count);
  for (std::size_t i = 0; i < count; ++i) {
    const auto& c = role_color(p, i < roles.size() ? roles[i] : Role::Free, free);
    for (int k = 0; k < 3; ++k) out[3 * i + k] = c[k];
  }
  return out;
}

void attribute(GLuint buffer, GLuint location) {
  glBindBuffer(GL_ARRAY_BUFFER, buffer);
  glEnableVertexAttribArray(location);
  glVertexAttribPointer(location, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
}

}  // namespace

Image read_pixels(int width, int height) {
  Image image;
  image.width = width;
  image.height = height;
  image.rgba.resize(static_cast<std::size_t>(width) * height * 4);
  std::vector<std::uint8_t> rows(image.rgba.size());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
  const std::size_t stride = static_cast<std::size_t>(width) * 4;
  for (int y = 0; y < height; ++y)
    std::copy_n(rows.data() + (height - 1 - y) * stride, stride, image.rgba.data() + y * stride);
  return image;
}

Result<std::unique_ptr<Renderer>> Renderer::create(const Palette& palette) {
  std::unique_ptr<Renderer> r(new Renderer());
  r->palette_ = palette;
  DEFORM_ASSIGN_OR_RETURN(const unsigned vs, compile(GL_VERTEX_SHADER, kVertexShader));
  auto fs = compile(GL_FRAGMENT_SHADER, kFragmentShader);
  if (!fs.is_ok()) {
    glDeleteShader(vs);
    return fs.status();
  }
  r->program_ = glCreateProgram();
  glAttachShader(r->program_, vs);
  glAttachShader(r->program_, *fs);
  glLinkProgram(r->program_);
  glDeleteShader(vs);
  glDeleteShader(*fs);
  GLint ok = 0;
  glGetProgramiv(r->program_, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetProgramInfoLog(r->program_, sizeof log - 1, nullptr, log);
    return internal_error(std::string("shader link failed: ") + log);
  }
  r->uniform_mvp_ = glGetUniformLocation(r->program_, "mvp");
  r->uniform_view_ = glGetUniformLocation(r->program_, "view");
  r->uniform_lit_ = glGetUniformLocation(r->program_, "lit");
  glGenVertexArrays(1, &r->vao_);
  glGenBuffers(4, r->buffers_);
  glBindVertexArray(r->vao_);
  for (GLuint k = 0; k < 3; ++k) attribute(r->buffers_[k], k);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r->buffers_[3]);
  glGenVertexArrays(1, &r->point_vao_);
  glGenBuffers(2, r->point_buffers_);
  glBindVertexArray(r->point_vao_);
  attribute(r->point_buffers_[0], 0);
  attribute(r->point_buffers_[1], 2);
  glVertexAttrib3f(1, 0, 0, 1);
  glBindVertexArray(0);
  return r;
}

Renderer::~Renderer() {
  glDeleteBuffers(4, buffers_);
  glDeleteBuffers(2, point_buffers_);
  glDeleteVertexArrays(1, &vao_);
  glDeleteVertexArrays(1, &point_vao_);
  glDeleteProgram(program_);
}

void Renderer::set_triangles(const Eigen::MatrixX3i& F, int vertex_count) {
  F_ = F;
  vertex_count_ = vertex_count;
  index_count_ = static_cast<int>(F.size());
  std::vector<unsigned> ids(static_cast<std::size_t>(F.size()));
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    for (int c = 0; c < 3; ++c) ids[3 * i + c] = static_cast<unsigned>(F(i, c));
  glBindVertexArray(vao_);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, buffers_[3]);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(ids.size() * sizeof(unsigned)),
               ids.data(), GL_STATIC_DRAW);
  glBindVertexArray(0);
  roles_.clear();
  set_positions(Eigen::MatrixX3d::Zero(vertex_count, 3));
  upload_colors();
}

void Renderer::set_positions(const Eigen::MatrixX3d& X) {
  upload(buffers_[0], to_floats(X));
  upload(buffers_[1], to_floats(vertex_normals(X, F_)));
}

void Renderer::set_vertex_roles(const std::vector<Role>& roles) {
  roles_ = roles;
  upload_colors();
}

void Renderer::upload_colors() {
  upload(buffers_[2],
         colors_of(palette_, roles_, static_cast<std::size_t>(vertex_count_), palette_.surface));
}

void Renderer::set_points(const Eigen::MatrixX3d& P, const std::vector<Role>& roles) {
  point_count_ = static_cast<int>(P.rows());
  upload(point_buffers_[0], to_floats(P));
  // Free control points in a neutral light grey, to tell them from the surface.
  upload(point_buffers_[1],
         colors_of(palette_, roles, static_cast<std::size_t>(P.rows()), {0.92f, 0.92f, 0.92f}));
}

void Renderer::draw(const Camera& camera) {
  glViewport(0, 0, camera.width(), camera.height());
  glClearColor(palette_.background[0], palette_.background[1], palette_.background[2], 1);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  glUseProgram(program_);
  const Eigen::Matrix4f mvp = camera.projection() * camera.view();
  glUniformMatrix4fv(uniform_mvp_, 1, GL_FALSE, mvp.data());
  glUniformMatrix4fv(uniform_view_, 1, GL_FALSE, camera.view().data());
  glUniform1i(uniform_lit_, 1);
  glBindVertexArray(vao_);
  glDrawElements(GL_TRIANGLES, index_count_, GL_UNSIGNED_INT, nullptr);
  if (point_count_ > 0) {
    // Control points stay visible through the surface they enclose.
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_PROGRAM_POINT_SIZE);
    glUniform1i(uniform_lit_, 0);
    glBindVertexArray(point_vao_);
    glDrawArrays(GL_POINTS, 0, point_count_);
  }
  glBindVertexArray(0);
  glUseProgram(0);
}

Result<Image> Renderer::render_image(const Camera& camera) {
  const int w = camera.width(), h = camera.height();
  GLint previous = 0;
  glGetIntegerv(GL_FRAMEBUFFER_BINDING, &previous);
  GLuint fbo = 0, color = 0, depth = 0;
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glGenRenderbuffers(1, &color);
  glBindRenderbuffer(GL_RENDERBUFFER, color);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
  glGenRenderbuffers(1, &depth);
  glBindRenderbuffer(GL_RENDERBUFFER, depth);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
  Result<Image> out = internal_error("offscreen framebuffer incomplete");
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE) {
    draw(camera);
    out = read_pixels(w, h);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, static_cast<GLuint>(previous));
  glDeleteRenderbuffers(1, &color);
  glDeleteRenderbuffers(1, &depth);
  glDeleteFramebuffers(1, &fbo);
  return out;
}

}  // namespace deform::view
