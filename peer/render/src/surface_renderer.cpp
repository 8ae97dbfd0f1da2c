#include "membrane/render/surface_renderer.hpp"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/surface.hpp"
#include "membrane/render/jpeg.hpp"
#include "membrane/render/offscreen_context.hpp"

namespace membrane::render {

namespace {

using Clock = std::chrono::steady_clock;
using Mat4 = Eigen::Matrix4f;
using Vec3d = Eigen::Vector3d;

double msSince(Clock::time_point start) { return std::chrono::duration<double, std::milli>(Clock::now() - start).count(); }

constexpr double kPi = 3.14159265358979323846;

// The surface colour when untinted, and the background.
constexpr std::array<float, 3> kSurfaceColour{0.80f, 0.62f, 0.55f};
constexpr std::array<float, 4> kBackground{0.11f, 0.12f, 0.14f, 1.0f};

// Phong: ambient, Lambert diffuse and a Blinn-Phong highlight from one light in eye space, per
// fragment. Gouraud (RendererOptions::shading): the same formula per vertex, interpolated.
const char* const kShadeFunction = R"(
uniform vec3 light;
vec3 shade(vec3 n, vec3 eyePosition, vec3 base) {
  vec3 v = normalize(-eyePosition);
  float diffuse = max(dot(n, light), 0.0);
  vec3 h = normalize(light + v);
  float highlight = pow(max(dot(n, h), 0.0), 40.0);
  return base * (0.22 + 0.78 * diffuse) + vec3(0.30 * highlight);
}
)";

const char* const kPhongVertexShader = R"(#version 120
attribute vec3 position;
attribute vec3 normal;
attribute vec3 colour;
uniform mat4 view;
uniform mat4 projection;
varying vec3 eyeNormal;
varying vec3 eyePosition;
varying vec3 baseColour;
void main() {
  vec4 p = view * vec4(position, 1.0);
  eyePosition = p.xyz;
  eyeNormal = mat3(view) * normal;
  baseColour = colour;
  gl_Position = projection * p;
}
)";

const char* const kPhongFragmentShader = R"(
varying vec3 eyeNormal;
varying vec3 eyePosition;
varying vec3 baseColour;
void main() { gl_FragColor = vec4(shade(normalize(eyeNormal), eyePosition, baseColour), 1.0); }
)";

const char* const kGouraudVertexShader = R"(
attribute vec3 position;
attribute vec3 normal;
attribute vec3 colour;
uniform mat4 view;
uniform mat4 projection;
varying vec3 shaded;
void main() {
  vec4 p = view * vec4(position, 1.0);
  shaded = shade(normalize(mat3(view) * normal), p.xyz, colour);
  gl_Position = projection * p;
}
)";

const char* const kGouraudFragmentShader = R"(#version 120
varying vec3 shaded;
void main() { gl_FragColor = vec4(shaded, 1.0); }
)";

// A shader from its parts: "#version 120", the shading function where `withShade`, the body.
GLuint compile(GLenum type, const char* body, bool withShade) {
  const GLuint shader = glCreateShader(type);
  const char* version = "#version 120\n";
  const bool versioned = std::string_view(body).starts_with("#version");
  const char* parts[3] = {versioned ? "" : version, withShade ? kShadeFunction : "", body};
  glShaderSource(shader, 3, parts, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[1024] = {};
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    glDeleteShader(shader);
    throw std::runtime_error(std::string("OSMesa: the frame shader does not compile: ") + log);
  }
  return shader;
}

struct CameraFrame {
  Vec3d eye;
  Vec3d forward, right, up;  // unit, right-handed: right = forward x world up
  double tanHalfFov = 1;
  double aspect = 1;
  double nearPlane = 0.1, farPlane = 10;
};

CameraFrame cameraFrame(const Bounds& b, const protocol::View& view) {
  const protocol::Camera& c = view.camera;
  CameraFrame f;
  const Vec3d centre(b.centre[0], b.centre[1], b.centre[2]);
  const Vec3d offset(std::cos(c.elevation) * std::sin(c.azimuth), std::sin(c.elevation),
                     std::cos(c.elevation) * std::cos(c.azimuth));
  f.eye = centre + b.radius * c.distance * offset;
  f.forward = -offset;
  f.right = f.forward.cross(Vec3d::UnitY()).normalized();
  f.up = f.right.cross(f.forward);
  f.tanHalfFov = std::tan(0.5 * c.fovDegrees * kPi / 180);
  f.aspect = double(view.width) / double(view.height);
  f.nearPlane = 0.5 * b.radius * (c.distance - 1);
  f.farPlane = b.radius * (c.distance + 1.5);
  return f;
}

Mat4 viewMatrix(const CameraFrame& f) {
  Mat4 m = Mat4::Identity();
  m.block<1, 3>(0, 0) = f.right.cast<float>().transpose();
  m.block<1, 3>(1, 0) = f.up.cast<float>().transpose();
  m.block<1, 3>(2, 0) = -f.forward.cast<float>().transpose();
  m(0, 3) = float(-f.right.dot(f.eye));
  m(1, 3) = float(-f.up.dot(f.eye));
  m(2, 3) = float(f.forward.dot(f.eye));
  return m;
}

Mat4 projectionMatrix(const CameraFrame& f) {
  Mat4 m = Mat4::Zero();
  const double n = f.nearPlane, fa = f.farPlane;
  m(0, 0) = float(1 / (f.tanHalfFov * f.aspect));
  m(1, 1) = float(1 / f.tanHalfFov);
  m(2, 2) = float(-(fa + n) / (fa - n));
  m(2, 3) = float(-2 * fa * n / (fa - n));
  m(3, 2) = -1;
  return m;
}

void checkView(const protocol::View& view) {
  // The same limits as protocol::viewFromJson, for views made in code.
  const protocol::View checked = protocol::viewFromJson(protocol::toJson(view), "view");
  (void)checked;
}

geometry::GridField atLevel(const geometry::GridField& positions, int level, protocol::CornerRule corner) {
  if (level == positions.level()) return positions;
  if (level < positions.level()) return geometry::restrictTo(positions, level);
  return geometry::subdivideTo(positions, level, corner);
}

}  // namespace

Bounds boundsOf(const geometry::GridField& positions) {
  if (positions.components() != 3) throw std::invalid_argument("boundsOf: positions need 3 components");
  std::array<double, 3> lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                           std::numeric_limits<double>::infinity()};
  std::array<double, 3> hi{-lo[0], -lo[1], -lo[2]};
  const auto v = positions.values();
  for (std::size_t i = 0; i < v.size(); i += 3) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(v[i + k])) throw std::invalid_argument("boundsOf: a position is not finite");
      lo[k] = std::min(lo[k], v[i + k]);
      hi[k] = std::max(hi[k], v[i + k]);
    }
  }
  Bounds b;
  for (int k = 0; k < 3; ++k) b.centre[k] = 0.5 * (lo[k] + hi[k]);
  double farthest = 0;
  for (std::size_t i = 0; i < v.size(); i += 3) {
    double d = 0;
    for (int k = 0; k < 3; ++k) d += (v[i + k] - b.centre[k]) * (v[i + k] - b.centre[k]);
    farthest = std::max(farthest, d);
  }
  b.radius = std::sqrt(farthest);
  if (!(b.radius > 0)) throw std::invalid_argument("boundsOf: the surface has no extent");
  // Mean edge length, scaled to level 0: an edge of level L is about edgeScale / 2^L long.
  const protocol::TetraGrid& g = positions.grid();
  double sum = 0;
  std::size_t count = 0;
  const int n = g.n();
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < 2 * n; ++c) {
      const double* a = positions.at(protocol::GridNode{r, c});
      const double* right = positions.at(protocol::GridNode{r, c + 1});
      const double* above = positions.at(protocol::GridNode{r + 1, c});
      double e1 = 0, e2 = 0;
      for (int k = 0; k < 3; ++k) {
        e1 += (right[k] - a[k]) * (right[k] - a[k]);
        e2 += (above[k] - a[k]) * (above[k] - a[k]);
      }
      sum += std::sqrt(e1) + std::sqrt(e2);
      count += 2;
    }
  }
  b.edgeScale = sum / double(count) * std::ldexp(1.0, positions.level());
  return b;
}

std::array<float, 3> ownerColour(std::uint16_t owner) {
  if (owner == 0) return kSurfaceColour;
  // Well-separated hues, then repeats: owners beyond eight share colours.
  static constexpr std::array<std::array<float, 3>, 8> kPalette{{{0.35f, 0.60f, 0.95f},
                                                                 {0.95f, 0.55f, 0.25f},
                                                                 {0.40f, 0.80f, 0.45f},
                                                                 {0.85f, 0.40f, 0.75f},
                                                                 {0.95f, 0.85f, 0.30f},
                                                                 {0.35f, 0.85f, 0.85f},
                                                                 {0.90f, 0.35f, 0.35f},
                                                                 {0.65f, 0.55f, 0.95f}}};
  return kPalette[(owner - 1) % kPalette.size()];
}

/// The GL side: one context, the shader program, a vertex buffer and one index buffer per level.
struct SurfaceRenderer::Gl {
  OffscreenContext context;
  JpegEncoder encoder;
  GLuint program = 0;
  GLint positionAttribute = -1, normalAttribute = -1, colourAttribute = -1;
  GLint viewUniform = -1, projectionUniform = -1, lightUniform = -1;
  GLuint vertexBuffer = 0, colourBuffer = 0;
  std::map<int, GLuint> indexBuffers;  // by level
  std::vector<float> vertices;         // staging: position and normal of every grid node
  std::vector<float> colours;

  Gl(int width, int height, Shading shading) : context(width, height, PixelFormat::Rgba8, DepthBuffer::Depth24) {
    context.makeCurrent();
    const bool phong = shading == Shading::Phong;
    const GLuint vs = compile(GL_VERTEX_SHADER, phong ? kPhongVertexShader : kGouraudVertexShader, !phong);
    const GLuint fs = compile(GL_FRAGMENT_SHADER, phong ? kPhongFragmentShader : kGouraudFragmentShader, phong);
    program = glCreateProgram();
    glAttachShader(program, vs);
    glAttachShader(program, fs);
    glLinkProgram(program);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = GL_FALSE;
    glGetProgramiv(program, GL_LINK_STATUS, &ok);
    if (ok != GL_TRUE) throw std::runtime_error("OSMesa: the frame shaders do not link");
    positionAttribute = glGetAttribLocation(program, "position");
    normalAttribute = glGetAttribLocation(program, "normal");
    colourAttribute = glGetAttribLocation(program, "colour");
    viewUniform = glGetUniformLocation(program, "view");
    projectionUniform = glGetUniformLocation(program, "projection");
    lightUniform = glGetUniformLocation(program, "light");
    glGenBuffers(1, &vertexBuffer);
    glGenBuffers(1, &colourBuffer);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glEnable(GL_CULL_FACE);  // a closed surface, outward counter-clockwise: back faces never show
    glCullFace(GL_BACK);
    glEnable(GL_SCISSOR_TEST);
    if (const GLenum e = glGetError(); e != GL_NO_ERROR) {
      throw std::runtime_error("OSMesa: GL error " + std::to_string(e) + " while setting up the frame renderer");
    }
  }

  ~Gl() {
    context.makeCurrent();
    for (auto& [level, buffer] : indexBuffers) glDeleteBuffers(1, &buffer);
    glDeleteBuffers(1, &vertexBuffer);
    glDeleteBuffers(1, &colourBuffer);
    glDeleteProgram(program);
  }

  GLuint indices(const protocol::TetraGrid& g) {
    if (auto found = indexBuffers.find(g.level()); found != indexBuffers.end()) return found->second;
    std::vector<GLuint> list;
    list.reserve(3 * g.triangleCount());
    for (protocol::FaceId f = 0; f < g.triangleCount(); ++f) {
      for (const protocol::GridNode p : g.faceNodes(f)) list.push_back(GLuint(g.index(p)));
    }
    GLuint buffer = 0;
    glGenBuffers(1, &buffer);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, buffer);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(list.size() * sizeof(GLuint)), list.data(), GL_STATIC_DRAW);
    indexBuffers[g.level()] = buffer;
    return buffer;
  }
};

SurfaceRenderer::SurfaceRenderer(Bounds bounds, RendererOptions options) : bounds_(bounds), options_(options) {
  if (!(bounds_.radius > 0) || !std::isfinite(bounds_.radius)) throw std::invalid_argument("renderer: the bounds need a radius > 0");
  if (options_.maxLevel < protocol::kMinLevel || options_.maxLevel > protocol::kMaxLevel) {
    throw std::invalid_argument("renderer: maxLevel must be a grid level");
  }
  if (!(options_.edgePixels > 0)) throw std::invalid_argument("renderer: edgePixels must be > 0");
}

SurfaceRenderer::~SurfaceRenderer() = default;

bool SurfaceRenderer::hasContext() const { return gl_ != nullptr; }

int SurfaceRenderer::chooseLevel(const protocol::View& view, int surfaceLevel) const {
  (void)surfaceLevel;  // above it the surface is subdivided, below it restricted: any level up to maxLevel
  const int top = options_.maxLevel;
  if (options_.fixedLevel) return std::clamp(*options_.fixedLevel, protocol::kMinLevel, top);
  // Pixels per unit length at the bounding sphere's front (the nearest the surface comes).
  const double tanHalf = std::tan(0.5 * view.camera.fovDegrees * kPi / 180);
  const double pixelsPerUnit = 0.5 * view.height / tanHalf / (bounds_.radius * (view.camera.distance - 0.5));
  // An edge of level L spans edgeScale / 2^L * pixelsPerUnit pixels.
  const double need = bounds_.edgeScale * pixelsPerUnit / options_.edgePixels;
  const int level = need <= 2 ? protocol::kMinLevel : int(std::ceil(std::log2(need)));
  return std::clamp(level, protocol::kMinLevel, top);
}

Frame SurfaceRenderer::render(const geometry::GridField& positions, const protocol::View& view, const std::optional<Tint>& tint) {
  checkView(view);
  if (positions.components() != 3) throw std::invalid_argument("render: positions need 3 components");
  if (tint && (tint->level < protocol::kMinLevel || tint->level > positions.level() ||
               tint->owner.size() != protocol::TetraGrid(tint->level).gridNodeCount())) {
    throw std::invalid_argument("render: the tint must have one owner per grid node of a level up to the surface's");
  }
  const auto start = Clock::now();
  if (!gl_ || gl_->context.width() < view.width || gl_->context.height() < view.height) {
    const int width = std::max(view.width, gl_ ? gl_->context.width() : 0);
    const int height = std::max(view.height, gl_ ? gl_->context.height() : 0);
    gl_.reset();
    gl_ = std::make_unique<Gl>(width, height, options_.shading);
  }
  Gl& gl = *gl_;
  gl.context.makeCurrent();

  Frame frame;
  frame.levelDrawn = chooseLevel(view, positions.level());
  const geometry::GridField surface = atLevel(positions, frame.levelDrawn, options_.corner);
  const geometry::GridField normals = geometry::vertexNormals(surface);
  const protocol::TetraGrid& g = surface.grid();
  const std::size_t nodes = g.gridNodeCount();
  gl.vertices.resize(6 * nodes);
  const auto p = surface.values();
  const auto nv = normals.values();
  for (std::size_t i = 0; i < nodes; ++i) {
    for (int k = 0; k < 3; ++k) {
      gl.vertices[6 * i + k] = float(p[3 * i + k]);
      gl.vertices[6 * i + 3 + k] = float(nv[3 * i + k]);
    }
  }
  glBindBuffer(GL_ARRAY_BUFFER, gl.vertexBuffer);
  glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(gl.vertices.size() * sizeof(float)), gl.vertices.data(), GL_STREAM_DRAW);
  glUseProgram(gl.program);
  glEnableVertexAttribArray(GLuint(gl.positionAttribute));
  glVertexAttribPointer(GLuint(gl.positionAttribute), 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glEnableVertexAttribArray(GLuint(gl.normalAttribute));
  glVertexAttribPointer(GLuint(gl.normalAttribute), 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<const void*>(3 * sizeof(float)));
  if (tint) {
    // Each node takes the owner of the physics node it lies in (the coarse node at or below it).
    const int shift = frame.levelDrawn - tint->level;
    const protocol::TetraGrid coarse(tint->level);
    gl.colours.resize(3 * nodes);
    for (std::size_t i = 0; i < nodes; ++i) {
      const protocol::GridNode fine = g.node(i);
      const protocol::GridNode at = shift >= 0 ? protocol::GridNode{fine.r >> shift, fine.c >> shift}
                                               : protocol::GridNode{fine.r << -shift, fine.c << -shift};
      const auto colour = ownerColour(tint->owner[coarse.index(at)]);
      std::copy(colour.begin(), colour.end(), gl.colours.begin() + std::ptrdiff_t(3 * i));
    }
    glBindBuffer(GL_ARRAY_BUFFER, gl.colourBuffer);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(gl.colours.size() * sizeof(float)), gl.colours.data(), GL_STREAM_DRAW);
    glEnableVertexAttribArray(GLuint(gl.colourAttribute));
    glVertexAttribPointer(GLuint(gl.colourAttribute), 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  } else {
    glDisableVertexAttribArray(GLuint(gl.colourAttribute));
    glVertexAttrib3f(GLuint(gl.colourAttribute), kSurfaceColour[0], kSurfaceColour[1], kSurfaceColour[2]);
  }

  const CameraFrame camera = cameraFrame(bounds_, view);
  const Mat4 viewM = viewMatrix(camera);
  const Mat4 projection = projectionMatrix(camera);
  glUniformMatrix4fv(gl.viewUniform, 1, GL_FALSE, viewM.data());  // Eigen is column-major, as GL
  glUniformMatrix4fv(gl.projectionUniform, 1, GL_FALSE, projection.data());
  const Eigen::Vector3f light = Eigen::Vector3f(-0.4f, 0.6f, 0.7f).normalized();  // eye space: upper left, towards the viewer
  glUniform3f(gl.lightUniform, light.x(), light.y(), light.z());

  glViewport(0, 0, view.width, view.height);
  glScissor(0, 0, view.width, view.height);
  glClearColor(kBackground[0], kBackground[1], kBackground[2], kBackground[3]);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, gl.indices(g));
  glDrawElements(GL_TRIANGLES, GLsizei(3 * g.triangleCount()), GL_UNSIGNED_INT, nullptr);
  glFinish();
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
  if (const GLenum e = glGetError(); e != GL_NO_ERROR) throw std::runtime_error("OSMesa: GL error " + std::to_string(e) + " while drawing a frame");
  frame.triangles = g.triangleCount();
  frame.drawMs = msSince(start);
  lastWidth_ = view.width;
  lastHeight_ = view.height;

  const auto encodeStart = Clock::now();
  frame.jpeg = gl.encoder.encode(RgbaImage{gl.context.bytePixels(), view.width, view.height, lastStrideBytes(), true}, view.quality);
  frame.encodeMs = msSince(encodeStart);
  return frame;
}

std::span<const std::uint8_t> SurfaceRenderer::lastPixels() const {
  if (!gl_) return {};
  return gl_->context.bytePixels();
}

std::size_t SurfaceRenderer::lastStrideBytes() const { return gl_ ? 4 * std::size_t(gl_->context.width()) : 0; }

std::optional<SurfacePoint> SurfaceRenderer::pick(const geometry::GridField& positions, const protocol::View& view, double x,
                                                  double y) const {
  checkView(view);
  if (!(x >= 0 && x < view.width && y >= 0 && y < view.height)) {
    throw std::invalid_argument("pick: pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") is outside the " +
                                std::to_string(view.width) + " x " + std::to_string(view.height) + " view");
  }
  const CameraFrame camera = cameraFrame(bounds_, view);
  // The ray through the pixel's point (x, y from the top left corner; pixel centres at +0.5).
  const double ndcX = 2 * x / view.width - 1;
  const double ndcY = 1 - 2 * y / view.height;
  const Vec3d direction =
      (camera.forward + ndcX * camera.tanHalfFov * camera.aspect * camera.right + ndcY * camera.tanHalfFov * camera.up).normalized();
  const int level = chooseLevel(view, positions.level());
  const geometry::GridField surface = atLevel(positions, level, options_.corner);
  const protocol::TetraGrid& g = surface.grid();
  std::optional<SurfacePoint> best;
  double nearest = std::numeric_limits<double>::infinity();
  for (protocol::FaceId f = 0; f < g.triangleCount(); ++f) {
    const auto corners = g.faceNodes(f);
    const double* a = surface.at(corners[0]);
    const double* b = surface.at(corners[1]);
    const double* c = surface.at(corners[2]);
    const Vec3d A(a[0], a[1], a[2]), B(b[0], b[1], b[2]), C(c[0], c[1], c[2]);
    // Moller-Trumbore, front faces only (what the renderer shows).
    const Vec3d e1 = B - A, e2 = C - A;
    const Vec3d h = direction.cross(e2);
    const double det = e1.dot(h);
    // det = -direction . (e1 x e2): > 0 when the ray meets the outward side (a front face).
    if (det < 1e-14) continue;  // back-facing or parallel
    const double inv = 1 / det;
    const Vec3d s = camera.eye - A;
    const double u = inv * s.dot(h);
    if (u < 0 || u > 1) continue;
    const Vec3d q = s.cross(e1);
    const double v = inv * direction.dot(q);
    if (v < 0 || u + v > 1) continue;
    const double t = inv * e2.dot(q);
    if (t <= 0 || t >= nearest) continue;
    nearest = t;
    best = SurfacePoint{level, f, {1 - u - v, u, v}, t / bounds_.radius};
  }
  return best;
}

}  // namespace membrane::render
