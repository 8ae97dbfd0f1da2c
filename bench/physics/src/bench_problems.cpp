#include "membrane/bench/bench_problems.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "membrane/bench/odeint_peers.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/physics/modes.hpp"
#include "membrane/physics/poke_loads.hpp"

namespace membrane::bench {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 normalised(Vec3 p) {
  const double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
  return {p[0] / r, p[1] / r, p[2] / r};
}

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

void checkLevel(const char* what, int level) {
  if (level < kMinProblemLevel || level > kMaxProblemLevel) {
    throw std::invalid_argument(std::string(what) + ": level " + std::to_string(level) + " is outside " +
                                std::to_string(kMinProblemLevel) + " .. " + std::to_string(kMaxProblemLevel));
  }
}

physics::State atRest(std::size_t n) {
  physics::State s;
  s.x.assign(n, 0.0);
  s.v.assign(n, 0.0);
  return s;
}

std::string materialText(const physics::Material& m) {
  auto text = [](double x) {
    std::string s = std::to_string(x);
    s.erase(s.find_last_not_of('0') + 1);
    if (s.back() == '.') s.pop_back();
    return s;
  };
  return "tension " + text(m.tension) + " N/m, density " + text(m.density) + " kg/m^2, damping " + text(m.damping) +
         " N s/m^3, " + (m.foundation == 0 ? std::string("no foundation") : "foundation " + text(m.foundation) + " N/m^3");
}

// "<prefix><level>" -> level, or nullopt.
std::optional<int> levelAfter(std::string_view name, std::string_view prefix) {
  if (!name.starts_with(prefix)) return std::nullopt;
  const std::string_view digits = name.substr(prefix.size());
  int level = 0;
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), level);
  if (error != std::errc() || end != digits.data() + digits.size() || digits.empty()) return std::nullopt;
  return level;
}

}  // namespace

physics::Material benchMaterial() {
  physics::Material m;
  m.tension = 1.0;
  m.density = 1.0;
  m.damping = 0.05;
  m.foundation = 0.0;
  return m;
}

// a'' + c a' + lambda a = 0, a(0) = A, a'(0) = 0, c = b / rho, zeta = c / 2:
//   under-damped (lambda > zeta^2, w^2 = lambda - zeta^2): a = A e^(-zeta t) (cos wt + zeta/w sin wt),
//     a' = -A (lambda / w) e^(-zeta t) sin wt;
//   over-damped (k^2 = zeta^2 - lambda): cosh and sinh in place of cos and sin, a' = -A (lambda / k) e^(-zeta t) sinh kt;
//   critical: a = A e^(-zeta t) (1 + zeta t), a' = -A zeta^2 t e^(-zeta t).
double ModeSolution::a(double t) const {
  const double zeta = 0.5 * dampingRate, d = lambda - zeta * zeta, decay = amplitude * std::exp(-zeta * t);
  if (d > 0) {
    const double w = std::sqrt(d);
    return decay * (std::cos(w * t) + zeta / w * std::sin(w * t));
  }
  if (d < 0) {
    const double k = std::sqrt(-d);
    return decay * (std::cosh(k * t) + zeta / k * std::sinh(k * t));
  }
  return decay * (1 + zeta * t);
}

double ModeSolution::aDot(double t) const {
  const double zeta = 0.5 * dampingRate, d = lambda - zeta * zeta, decay = amplitude * std::exp(-zeta * t);
  if (d > 0) {
    const double w = std::sqrt(d);
    return -decay * lambda / w * std::sin(w * t);
  }
  if (d < 0) {
    const double k = std::sqrt(-d);
    return -decay * lambda / k * std::sinh(k * t);
  }
  return -decay * zeta * zeta * t;
}

void ModeSolution::at(double t, std::span<double> x, std::span<double> v) const {
  if (x.size() != u.size() || v.size() != u.size()) {
    throw std::invalid_argument("ModeSolution::at: x and v must have " + std::to_string(u.size()) + " entries");
  }
  const double at = a(t), atDot = aDot(t);
  for (std::size_t i = 0; i < u.size(); ++i) {
    x[i] = at * u[i];
    v[i] = atDot * u[i];
  }
}

BenchProblem modeProblem(int level) {
  checkLevel("modeProblem", level);
  const physics::Material material = benchMaterial();
  geometry::GridField rest = geometry::spherePositions(level);
  const physics::MembraneModel model(rest, material);

  physics::ModeOptions options;
  options.count = kModeIndex + 1;
  const physics::Modes modes = physics::lowestModes(model.stiffnessMatrix(), model.mass(), options);

  ModeSolution mode;
  mode.index = kModeIndex;
  mode.lambda = modes.values(kModeIndex);
  mode.dampingRate = material.damping / material.density;
  mode.residual = modes.maxResidual;
  mode.u.resize(model.size());
  double largest = 0;
  for (std::size_t i = 0; i < model.size(); ++i) {
    mode.u[i] = modes.vectors(Eigen::Index(i), kModeIndex);
    largest = std::max(largest, std::abs(mode.u[i]));
  }
  mode.amplitude = 1.0 / largest;

  physics::State start = atRest(model.size());
  mode.at(0.0, start.x, start.v);

  BenchProblem problem{
      .name = "mode_l" + std::to_string(level),
      .description = "unit sphere at level " + std::to_string(level) + ", started at rest in mode " +
                     std::to_string(kModeIndex) + " (the lowest l = 2 mode, lambda " + std::to_string(mode.lambda) +
                     " 1/s^2) scaled to max |x| = 1, no forces; " + materialText(material),
      .rest = std::move(rest),
      .material = material,
      .pokes = {},
      .start = std::move(start),
      .duration = 1.0,
      .mode = std::move(mode),
  };
  return problem;
}

geometry::GridField blobSurface(int level) {
  checkLevel("blobSurface", level);
  geometry::GridField positions = geometry::spherePositions(level);
  const Vec3 bump = normalised({0.3, 1.0, 0.5});
  const double width = 0.5;
  const auto values = positions.values();
  for (std::size_t i = 0; i + 2 < values.size(); i += 3) {
    const Vec3 p{values[i], values[i + 1], values[i + 2]};  // on the unit sphere
    const double d2 = (p[0] - bump[0]) * (p[0] - bump[0]) + (p[1] - bump[1]) * (p[1] - bump[1]) +
                      (p[2] - bump[2]) * (p[2] - bump[2]);
    const double scale = 1.0 + 0.25 * std::exp(-d2 / (width * width));
    values[i] = 1.6 * p[0] * scale;
    values[i + 1] = 1.0 * p[1] * scale;
    values[i + 2] = 0.7 * p[2] * scale;
  }
  positions.syncDuplicates();
  return positions;
}

BenchProblem pokedBlobProblem(int level) {
  checkLevel("pokedBlobProblem", level);
  const physics::Material material = benchMaterial();
  geometry::GridField rest = blobSurface(level);

  // The face whose centroid on the unit sphere (the blob's parameter) is nearest the direction.
  const geometry::GridField sphere = geometry::spherePositions(level);
  const protocol::TetraGrid& grid = sphere.grid();
  const Vec3 target = normalised({1.0, 0.3, 0.4});
  protocol::FaceId best = 0;
  double bestDot = -std::numeric_limits<double>::infinity();
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    Vec3 c{0, 0, 0};
    for (const protocol::GridNode p : grid.faceNodes(f)) {
      for (int k = 0; k < 3; ++k) c[std::size_t(k)] += sphere.at(p)[k];
    }
    const double d = dot(normalised(c), target);
    if (d > bestDot) {
      bestDot = d;
      best = f;
    }
  }
  protocol::Poke poke;
  poke.level = level;
  poke.face = best;
  poke.barycentric = {1.0 / 3, 1.0 / 3, 1.0 / 3};
  poke.forceNewtons = 1.0;
  poke.radius = 0.2;
  poke.onsetSeconds = 0.05;
  poke.durationSeconds = 0.3;

  const std::size_t n = grid.distinctNodeCount();
  const std::string name = level == 6 ? std::string("poked_blob") : "poked_blob_l" + std::to_string(level);
  BenchProblem problem{
      .name = name,
      .description = "ellipsoid 1.6 : 1 : 0.7 with a 25% bump at level " + std::to_string(level) +
                     ", at rest, poked with 1 N over 0.2 m from 0.05 s for 0.3 s (face " + std::to_string(best) + "); " +
                     materialText(material),
      .rest = std::move(rest),
      .material = material,
      .pokes = {poke},
      .start = atRest(n),
      .duration = 0.6,
      .mode = std::nullopt,
  };
  return problem;
}

BenchProblem benchProblem(std::string_view name) {
  if (const auto level = levelAfter(name, "mode_l")) return modeProblem(*level);
  if (name == "poked_blob") return pokedBlobProblem(6);
  if (const auto level = levelAfter(name, "poked_blob_l")) return pokedBlobProblem(*level);
  throw std::invalid_argument("unknown bench problem \"" + std::string(name) +
                              "\" (mode_l<level>, poked_blob, poked_blob_l<level>; levels " +
                              std::to_string(kMinProblemLevel) + " .. " + std::to_string(kMaxProblemLevel) + ")");
}

bool isBenchProblem(std::string_view name) {
  std::optional<int> level = levelAfter(name, "mode_l");
  if (!level) level = levelAfter(name, "poked_blob_l");
  if (name == "poked_blob") level = 6;
  return level && *level >= kMinProblemLevel && *level <= kMaxProblemLevel;
}

Reference referenceSolution(const BenchProblem& problem, double tolerance) {
  Reference reference;
  const double tEnd = problem.start.t + problem.duration;
  if (problem.mode) {
    reference.method = "exact_mode";
    reference.x.resize(problem.nodes());
    reference.v.resize(problem.nodes());
    problem.mode->at(tEnd, reference.x, reference.v);
    return reference;
  }
  if (!(tolerance > 0)) {
    throw std::invalid_argument("referenceSolution: tolerance must be positive, got " + std::to_string(tolerance));
  }
  const physics::MembraneModel model(problem.rest, problem.material);
  const physics::PokeLoads loads(problem.rest, problem.pokes);
  physics::Tolerances tolerances;
  tolerances.absolute = tolerance;
  tolerances.relative = tolerance;
  tolerances.minStep = 1e-12;
  OdeintRun run = runOdeintPeer("odeint_rkf78", model, loads, problem.start, tEnd, tolerances, 1e-4);
  reference.method = "odeint_rkf78";
  reference.tolerance = tolerance;
  reference.seconds = run.seconds;
  reference.steps = run.acceptedSteps;
  reference.x = std::move(run.x);
  reference.v = std::move(run.v);
  return reference;
}

}  // namespace membrane::bench
