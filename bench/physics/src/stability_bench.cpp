#include "membrane/bench/stability_bench.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <numbers>
#include <ostream>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/geometry/sphere.hpp"
#include "membrane/geometry/vec3.hpp"
#include "membrane/physics/integrators.hpp"
#include "membrane/physics/poke_loads.hpp"
#include "membrane/physics/simulator.hpp"
#include "membrane/physics/sparse_cholesky.hpp"

namespace membrane::bench {
namespace {

using Clock = std::chrono::steady_clock;
using geometry::Vec3;

constexpr int kMinCaseLevel = 4;
constexpr int kMaxCaseLevel = 9;
constexpr double kTinyEnergy = 1e-300;  // J, the floor of energy_ratio's denominator
constexpr double kAutoTarget = 1.2;     // auto's time over the faster plain method (issue 16)
constexpr int kMaxRounds = 15;          // timed rounds of a case at most, with repeats > 1...
constexpr double kRoundsSeconds = 0.2;  // ...taken until the fastest's runs add up to this

constexpr std::array<std::string_view, 3> kImplicit{"implicit_euler", "implicit_trapezoid", "implicit_bdf2"};

// "1e-06" -> "1e-6", "1e+06" -> "1e6", "0.03" -> "3e-2": the value as a case name spells it.
std::string spelled(double value) {
  if (value == 0) return "0";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.0e", value);
  std::string s = buffer;
  const std::size_t e = s.find('e');
  std::string mantissa = s.substr(0, e), exponent = s.substr(e + 1);
  const bool negative = exponent[0] == '-';
  exponent.erase(0, 1);
  exponent.erase(0, std::min(exponent.find_first_not_of('0'), exponent.size() - 1));
  if (exponent == "0") return mantissa;
  return mantissa + "e" + (negative ? "-" : "") + exponent;
}

std::string number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", value);
  return buffer;
}

// The base case: see the header.
StabilityCase baseCase() {
  StabilityCase c;
  c.name = "base_l5";
  c.parameter = "base";
  c.value = 0;
  c.description = "level-5 sphere, tension 1 N/m, density 1 kg/m^2, damping 0.1, poke 1 N, dt 1e-2 s";
  return c;
}

StabilityCase varied(const std::string& parameter, double value, const std::string& what) {
  StabilityCase c = baseCase();
  c.parameter = parameter;
  c.value = value;
  c.name = parameter + "_" + spelled(value) + "_l" + std::to_string(c.level);
  c.description = what + " (else the base case)";
  return c;
}

// The poke of every case: bench-sphere's, with the case's force.
protocol::Poke casePoke(double newtons) {
  protocol::Poke poke;
  poke.level = 2;
  poke.face = 21;
  poke.barycentric = {0.25, 0.25, 0.5};
  poke.forceNewtons = newtons;
  poke.radius = 0.3;
  poke.onsetSeconds = 0.0;
  poke.durationSeconds = 0.2;
  return poke;
}

struct SurfaceQuality {
  double minAngleDeg = 180, maxAngleDeg = 0, shortestEdge = std::numeric_limits<double>::infinity();
};

SurfaceQuality quality(const geometry::GridField& positions) {
  SurfaceQuality q;
  const auto& grid = positions.grid();
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    for (int k = 0; k < 3; ++k) {
      const Vec3 o = geometry::load(positions, t[std::size_t(k)]);
      const Vec3 a = geometry::load(positions, t[std::size_t((k + 1) % 3)]);
      const Vec3 b = geometry::load(positions, t[std::size_t((k + 2) % 3)]);
      using geometry::operator-;
      const Vec3 u = a - o, v = b - o;
      const double angle = std::atan2(geometry::norm(geometry::cross(u, v)), geometry::dot(u, v)) * 180 / std::numbers::pi;
      q.minAngleDeg = std::min(q.minAngleDeg, angle);
      q.maxAngleDeg = std::max(q.maxAngleDeg, angle);
      q.shortestEdge = std::min(q.shortestEdge, geometry::norm(u));
    }
  }
  return q;
}

geometry::GridField restSurface(const StabilityCase& c) {
  return c.surface == StabilitySurface::Sliver ? sliverSurface(c.level) : geometry::spherePositions(c.level);
}

// E = v'Mv/2 + x'(K + F)x/2 from the model's mass and matrix (not MembraneModel::energy).
double energyOf(const physics::MembraneModel& model, const physics::State& s) {
  const std::size_t n = model.size();
  const Eigen::Map<const Eigen::VectorXd> x(s.x.data(), Eigen::Index(n));
  const Eigen::VectorXd Kx = model.stiffnessMatrix() * x;
  double e = 0;
  for (std::size_t i = 0; i < n; ++i) e += model.mass()[i] * s.v[i] * s.v[i] + s.x[i] * Kx[Eigen::Index(i)];
  return 0.5 * e;
}

// The header's bound on E(t): (sqrt(E0) + sum_p |f_p|_{M^-1} * active time of p by t / sqrt 2)^2.
double energyBound(const physics::MembraneModel& model, const physics::PokeLoads& loads,
                   std::span<const protocol::Poke> pokes, double e0, double t) {
  double root = std::sqrt(std::max(e0, 0.0));
  for (std::size_t p = 0; p < pokes.size(); ++p) {
    double norm2 = 0;
    for (const auto& [node, share] : loads.weights(p)) {
      const double f = pokes[p].forceNewtons * share;
      norm2 += f * f / model.mass()[node];
    }
    const double active = std::clamp(t - pokes[p].onsetSeconds, 0.0, pokes[p].durationSeconds);
    root += std::sqrt(norm2) * active / std::numbers::sqrt2;
  }
  return root * root;
}

bool isIntegrator(const std::string& name) {
  if (name == "auto") return true;
  const auto names = physics::integratorNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

void validate(const StabilityBenchOptions& options) {
  if (options.cases.empty()) throw std::invalid_argument("bench stability: cases is empty; give at least one case");
  for (const std::string& name : options.only) {
    const bool known = std::any_of(options.cases.begin(), options.cases.end(), [&](const StabilityCase& c) { return c.name == name; });
    if (!known) {
      std::string list;
      for (const StabilityCase& c : options.cases) list += (list.empty() ? "" : ", ") + c.name;
      throw std::invalid_argument("bench stability: only: \"" + name + "\" is not a case (" + list + ")");
    }
  }
  if (options.integrators.empty()) throw std::invalid_argument("bench stability: integrators is empty");
  for (const std::string& name : options.integrators) {
    if (!isIntegrator(name)) {
      std::string list;
      for (const std::string_view known : physics::integratorNames()) list += std::string(known) + ", ";
      throw std::invalid_argument("bench stability: integrators: unknown integrator \"" + name + "\" (" + list + "auto)");
    }
  }
  if (options.repeats < 1) throw std::invalid_argument("bench stability: repeats is " + std::to_string(options.repeats) + "; it must be at least 1");
  if (!(options.tolerance > 0 && options.tolerance <= 0.1)) {
    throw std::invalid_argument("bench stability: tolerance is " + number(options.tolerance) + "; it must be in (0, 0.1]");
  }
  for (const StabilityCase& c : options.cases) {
    const std::string where = "bench stability: case " + c.name + ": ";
    if (c.level < kMinCaseLevel || c.level > kMaxCaseLevel) {
      throw std::invalid_argument(where + "level " + std::to_string(c.level) + " is outside " + std::to_string(kMinCaseLevel) +
                                  " .. " + std::to_string(kMaxCaseLevel));
    }
    if (!(c.duration > 0) || !std::isfinite(c.duration)) throw std::invalid_argument(where + "duration must be positive");
    if (c.stepBudget == 0) throw std::invalid_argument(where + "stepBudget must be positive");
    if (c.dt && !(*c.dt > 0 && std::isfinite(*c.dt))) throw std::invalid_argument(where + "dt must be positive");
    if (!std::isfinite(c.pokeNewtons)) throw std::invalid_argument(where + "pokeNewtons must be finite");
    const auto& m = c.material;
    if (!(m.tension > 0) || !(m.density > 0) || !(m.damping >= 0) || !(m.foundation >= 0)) {
      throw std::invalid_argument(where + "material: tension and density must be positive, damping and foundation not negative");
    }
  }
}

struct RunResult {
  std::string outcome, message, finalMethod;
  physics::SimulationStats stats;
  std::size_t steps = 0;
  double tReached = 0, energy = 0, bound = 0, ratio = 0, maxAbsX = 0, seconds = 0;
  bool finite = true;
};

RunResult runOne(const StabilityCase& c, const geometry::GridField& rest, const std::string& integrator,
                 const physics::Tolerances& tolerances) {
  RunResult r;
  const std::vector<protocol::Poke> pokes{casePoke(c.pokeNewtons)};
  physics::SimulationSettings settings;
  settings.method = integrator;
  settings.tolerances = tolerances;
  settings.dt = c.dt;
  settings.stiffAuto = false;  // "auto" watches regardless; the others stay what they are
  try {
    physics::Simulator sim(rest, c.material, settings, pokes);
    const physics::PokeLoads loads(rest, pokes);
    const double e0 = energyOf(sim.model(), sim.state());
    const auto start = Clock::now();
    const physics::RunReport report = sim.advanceTo(c.duration, c.stepBudget);
    r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    r.steps = report.steps;
    r.message = report.message;
    r.stats = sim.stats();
    r.finalMethod = std::string(sim.method());

    const physics::State& s = sim.state();
    r.tReached = s.t;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.v[i])) r.finite = false;
      r.maxAbsX = std::max(r.maxAbsX, std::abs(s.x[i]));
    }
    r.energy = energyOf(sim.model(), s);
    r.bound = energyBound(sim.model(), loads, pokes, e0, s.t);
    r.ratio = r.energy / std::max(r.bound, kTinyEnergy);
    if (!std::isfinite(r.energy)) r.finite = false;

    switch (report.outcome) {
      case physics::RunOutcome::Completed:
        r.outcome = r.stats.switchedAt ? "switched_to_implicit" : "stable";
        break;
      case physics::RunOutcome::UnstableDetected: r.outcome = "unstable_detected"; break;
      case physics::RunOutcome::BudgetExhausted: r.outcome = "budget_exhausted"; break;
    }
    if (!r.finite || !(r.ratio <= physics::kBlowUpFactor)) {
      r.message = "the final state (" + std::string(physics::toString(report.outcome)) + ") " +
                  (r.finite ? "has energy " + number(r.energy) + " J, " + number(r.ratio) + " x the bound " +
                                  number(r.bound) + " J"
                            : std::string("is not finite")) +
                  (r.message.empty() ? "" : "; " + r.message);
      r.outcome = "failed";
    }
  } catch (const std::exception& e) {
    r.outcome = "failed";
    r.message = std::string("threw: ") + e.what();
    r.finite = false;
  }
  return r;
}

// The switch's cost model (physics::SolveCosts) beside what this machine measures: one
// factorisation, the median of 5 solves and of 21 right-hand sides, of the matrix BDF2 factors
// at a step of 1e-3 s.
nlohmann::ordered_json solveCostsJson(const physics::MembraneModel& model) {
  const std::size_t n = model.size();
  const double g = 1e-3;
  Eigen::SparseMatrix<double> A = g * g * model.stiffnessMatrix();
  for (Eigen::Index i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += model.mass()[std::size_t(i)] + g * model.dampingDiagonal()[std::size_t(i)];
  const auto bdf2 = physics::makeIntegrator("implicit_bdf2");
  const physics::SolveCosts costs = *bdf2->solveCosts(model);
  physics::SparseCholesky cholesky;
  cholesky.factorize(A);
  const auto median = [](int count, const auto& run) {
    std::vector<double> times;
    for (int k = 0; k < count; ++k) {
      const auto start = Clock::now();
      run();
      times.push_back(std::chrono::duration<double>(Clock::now() - start).count());
    }
    std::sort(times.begin(), times.end());
    return times[times.size() / 2];
  };
  std::vector<double> b(n, 1.0), x(n), v(n, 0.1), a(n);
  const double solve = median(5, [&] { cholesky.solve(b, x); });
  const double rhs = median(21, [&] { model.acceleration(b, v, {}, a); });
  return {{"factor_nonzeros", costs.factorNonzeros},
          {"factor_flops", costs.factorFlops},
          {"model", {{"factorization_rhs", costs.factorization}, {"solve_rhs", costs.solve},
                     {"least_factorization_rhs", physics::leastFactorizationRhs(n)}}},
          {"measured", {{"factorization_rhs", cholesky.factorSeconds() / rhs}, {"solve_rhs", solve / rhs}, {"rhs_seconds", rhs}}}};
}

nlohmann::ordered_json nullable(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json materialJson(const physics::Material& m) {
  return {{"tension", m.tension}, {"density", m.density}, {"damping", m.damping}, {"foundation", m.foundation}};
}

}  // namespace

geometry::GridField sliverSurface(int level) {
  if (level < kMinCaseLevel || level > kMaxCaseLevel) {
    throw std::invalid_argument("sliverSurface: level " + std::to_string(level) + " is outside " +
                                std::to_string(kMinCaseLevel) + " .. " + std::to_string(kMaxCaseLevel));
  }
  geometry::GridField positions = geometry::spherePositions(level);
  const auto& grid = positions.grid();
  const int n = grid.n();
  // Nodes at fixed places of the level-4 lattice (scaled to this level), inside the strip and
  // apart from each other, each moved a fraction of the way towards the middle of the edge
  // (ring 0, ring 1) of its ring: the triangle (node, ring 0, ring 1) flattens (an angle near
  // 180 degrees, two near 0), its neighbours stretch; none flips or degenerates.
  constexpr std::array<std::array<int, 2>, 8> kAt{{{2, 4}, {4, 10}, {6, 20}, {8, 5}, {10, 15}, {12, 25}, {14, 8}, {5, 30}}};
  constexpr std::array<double, 8> kFraction{0.9, 0.99, 0.999, 0.9999, 0.99999, 0.95, 0.995, 0.9995};
  const int scale = n / 16;
  for (std::size_t k = 0; k < kAt.size(); ++k) {
    const protocol::GridNode node{kAt[k][0] * scale, kAt[k][1] * scale};
    const protocol::DistinctId id = grid.distinctId(node);
    const protocol::Neighbours ring = grid.neighbours(id);
    const Vec3 p = geometry::load(positions, id);
    const Vec3 a = geometry::load(positions, ring.ids[0]), b = geometry::load(positions, ring.ids[1]);
    double* out = positions.at(grid.canonicalNode(id));
    for (int j = 0; j < 3; ++j) {
      const double middle = 0.5 * (a[std::size_t(j)] + b[std::size_t(j)]);
      out[j] = p[std::size_t(j)] + kFraction[k] * (middle - p[std::size_t(j)]);
    }
  }
  positions.syncDuplicates();
  return positions;
}

std::vector<StabilityCase> stabilityCases(StabilityBenchSize size) {
  std::vector<StabilityCase> all;
  all.push_back(baseCase());
  for (const double T : {1e-2, 1e2, 1e4, 1e6}) {
    StabilityCase c = varied("tension", T, "tension " + number(T) + " N/m, wave speed " + number(std::sqrt(T)) + " m/s");
    c.material.tension = T;
    all.push_back(c);
  }
  for (const double rho : {1e-6, 1e-4, 1e-2, 1e2}) {
    StabilityCase c = varied("density", rho, "density " + number(rho) + " kg/m^2, wave speed " + number(1 / std::sqrt(rho)) + " m/s");
    c.material.density = rho;
    all.push_back(c);
  }
  for (const double b : {0.0, 1e4}) {
    StabilityCase c = varied("damping", b, b == 0 ? std::string("no damping") : "damping " + number(b) + " N s/m^3 (overdamped)");
    c.material.damping = b;
    all.push_back(c);
  }
  for (const double F : {1e-3, 1e3, 1e6}) {
    StabilityCase c = varied("poke", F, "a poke of " + number(F) + " N");
    c.pokeNewtons = F;
    all.push_back(c);
  }
  for (const double h : {1e-4, 1e-3, 3e-2, 1e-1}) {
    StabilityCase c = varied("dt", h, "fixed-step methods at dt " + number(h) + " s (the adaptive ones' first step)");
    c.dt = h;
    all.push_back(c);
  }
  {
    StabilityCase c = baseCase();
    c.name = "dt_stable_l5";
    c.parameter = "dt";
    c.value = 0;
    c.dt.reset();
    c.description = "no dt: explicit fixed-step methods at 0.8 of their stability limit, implicit ones at 1e-2 s";
    all.push_back(c);
  }
  for (const int level : {4, 6, 7, 8, 9}) {
    StabilityCase c = baseCase();
    c.name = "level_" + std::to_string(level);
    c.parameter = "level";
    c.value = level;
    c.level = level;
    // Above level 6 a step costs more and the stable steps are shorter: less simulated time.
    const std::map<int, std::pair<double, std::size_t>> shorter{{7, {0.5, 10000}}, {8, {0.2, 4000}}, {9, {0.05, 1000}}};
    if (const auto it = shorter.find(level); it != shorter.end()) std::tie(c.duration, c.stepBudget) = it->second;
    c.description = "level-" + std::to_string(level) + " sphere, " + number(c.duration) + " s";
    all.push_back(c);
  }
  for (const int level : {5, 6}) {
    StabilityCase c = baseCase();
    c.name = "sliver_l" + std::to_string(level);
    c.parameter = "sliver";
    c.value = level;
    c.level = level;
    c.surface = StabilitySurface::Sliver;
    c.description = "level-" + std::to_string(level) + " sphere with 8 nodes moved 90% to 99.999% of the way onto an edge of their ring";
    all.push_back(c);
  }
  if (size == StabilityBenchSize::Full) return all;
  const std::array<std::string_view, 9> quick{"base_l5",        "tension_1e6_l5", "density_1e-6_l5", "damping_0_l5", "damping_1e4_l5",
                                              "poke_1e6_l5",    "dt_1e-1_l5",     "level_4",         "sliver_l5"};
  std::vector<StabilityCase> subset;
  for (const StabilityCase& c : all) {
    if (std::find(quick.begin(), quick.end(), c.name) != quick.end()) subset.push_back(c);
  }
  return subset;
}

StabilityBenchOptions stabilityBenchOptions(StabilityBenchSize size) {
  StabilityBenchOptions options;
  options.size = size;
  options.cases = stabilityCases(size);
  return options;
}

void runStabilityBench(const StabilityBenchOptions& options, std::ostream& jsonLines, std::ostream* progress) {
  validate(options);
  const auto began = Clock::now();
  physics::Tolerances tolerances;
  tolerances.absolute = tolerances.relative = options.tolerance;

  std::map<std::string, std::map<std::string, int>> counts;  // integrator -> outcome -> runs
  for (const std::string& integrator : options.integrators) {
    for (const char* outcome : {"stable", "switched_to_implicit", "unstable_detected", "budget_exhausted", "failed"}) {
      counts[integrator][outcome] = 0;
    }
  }
  std::vector<std::string> violations;
  std::map<std::string, std::map<std::string, std::pair<double, bool>>> seconds;  // case -> integrator -> (seconds, completed)
  bool nothingFailed = true, implicitStable = true, autoCompletes = true;
  int caseCount = 0, runCount = 0;

  for (const StabilityCase& c : options.cases) {
    if (!options.only.empty() && std::find(options.only.begin(), options.only.end(), c.name) == options.only.end()) continue;
    ++caseCount;
    const geometry::GridField rest = restSurface(c);
    const SurfaceQuality q = quality(rest);
    const physics::MembraneModel model(rest, c.material);
    const physics::MembraneModel::Spectrum spectrum = model.spectrum();

    nlohmann::ordered_json head;
    head["bench"] = "stability";
    head["kind"] = "case";
    head["case"] = c.name;
    head["parameter"] = c.parameter;
    head["value"] = c.value;
    head["description"] = c.description;
    head["level"] = c.level;
    head["nodes"] = model.size();
    head["surface"] = c.surface == StabilitySurface::Sliver ? "sliver" : "sphere";
    head["material"] = materialJson(c.material);
    head["poke_n"] = c.pokeNewtons;
    head["dt"] = c.dt ? nlohmann::ordered_json(*c.dt) : nlohmann::ordered_json(nullptr);
    head["duration"] = c.duration;
    head["step_budget"] = c.stepBudget;
    head["omega_max"] = std::sqrt(spectrum.omegaMaxSquared);
    head["stable_dt"] = {{"rk4", physics::makeIntegrator("rk4")->stableStep(spectrum)},
                         {"symplectic_euler", physics::makeIntegrator("symplectic_euler")->stableStep(spectrum)},
                         {"rkf45", physics::makeIntegrator("rkf45")->stableStep(spectrum)}};
    if (std::find(options.integrators.begin(), options.integrators.end(), "auto") != options.integrators.end()) {
      head["solve_costs"] = solveCostsJson(model);
    }
    head["min_angle_deg"] = q.minAngleDeg;
    head["max_angle_deg"] = q.maxAngleDeg;
    head["shortest_edge"] = q.shortestEdge;
    jsonLines << head.dump() << '\n' << std::flush;

    // Each integrator once; then, with repeats, the same runs again (they are deterministic)
    // in rounds that take turns, so that a machine that slows down or speeds up meanwhile does
    // so for all of them alike, and more rounds (up to kMaxRounds) while the fastest's runs add
    // up to less than kRoundsSeconds: the median time.
    std::map<std::string, RunResult> results;
    std::map<std::string, std::vector<double>> times;
    for (const std::string& integrator : options.integrators) {
      results[integrator] = runOne(c, rest, integrator, tolerances);
      times[integrator].push_back(results[integrator].seconds);
    }
    if (options.repeats > 1) {
      for (int round = 1; round < kMaxRounds; ++round) {
        double fastest = std::numeric_limits<double>::infinity();
        for (const auto& [integrator, t] : times) fastest = std::min(fastest, std::accumulate(t.begin(), t.end(), 0.0));
        if (round >= options.repeats && fastest >= kRoundsSeconds) break;
        for (const std::string& integrator : options.integrators) times[integrator].push_back(runOne(c, rest, integrator, tolerances).seconds);
      }
      for (auto& [integrator, t] : times) {
        std::sort(t.begin(), t.end());
        results[integrator].seconds = t[t.size() / 2];
      }
    }
    for (const std::string& integrator : options.integrators) {
      ++runCount;
      const auto method = integrator == "auto" ? physics::makeIntegrator("rkf45") : physics::makeIntegrator(integrator);
      const bool adaptive = method->adaptive();
      // The step a fixed-step method runs: the case's, or the simulator's default.
      std::optional<double> dt = c.dt;
      if (!dt && !adaptive) dt = method->implicit() ? 1e-2 : 0.8 * method->stableStep(spectrum);
      const RunResult& r = results[integrator];
      seconds[c.name][integrator] = {r.seconds, r.outcome == "stable" || r.outcome == "switched_to_implicit"};

      nlohmann::ordered_json line;
      line["bench"] = "stability";
      line["kind"] = "run";
      line["case"] = c.name;
      line["level"] = c.level;
      line["nodes"] = model.size();
      line["integrator"] = integrator;
      line["tolerance"] = adaptive ? nlohmann::ordered_json(options.tolerance) : nlohmann::ordered_json(nullptr);
      line["dt"] = dt ? nlohmann::ordered_json(*dt) : nlohmann::ordered_json(nullptr);
      line["duration"] = c.duration;
      line["step_budget"] = c.stepBudget;
      line["outcome"] = r.outcome;
      line["message"] = r.message;
      line["steps"] = r.steps;
      line["rejected_steps"] = r.stats.rejectedSteps;
      line["rhs_evals"] = r.stats.rhsEvaluations;
      line["factorizations"] = r.stats.factorizations;
      line["analyses"] = r.stats.analyses;
      line["switched_at"] = r.stats.switchedAt ? nlohmann::ordered_json(*r.stats.switchedAt) : nlohmann::ordered_json(nullptr);
      line["final_method"] = r.finalMethod;
      line["t_reached"] = r.tReached;
      line["energy"] = nullable(r.energy);
      line["energy_bound"] = r.bound;
      line["energy_ratio"] = nullable(r.ratio);
      line["max_abs_x"] = nullable(r.maxAbsX);
      line["finite"] = r.finite;
      line["seconds"] = r.seconds;
      line["timed_runs"] = times[integrator].size();
      jsonLines << line.dump() << '\n' << std::flush;

      ++counts[integrator][r.outcome];
      const bool implicit = std::find(kImplicit.begin(), kImplicit.end(), integrator) != kImplicit.end();
      const bool failed = r.outcome == "failed";
      const bool implicitUnstable = implicit && r.outcome != "stable";
      const bool autoIncomplete = integrator == "auto" && r.outcome != "stable" && r.outcome != "switched_to_implicit";
      nothingFailed = nothingFailed && !failed;
      implicitStable = implicitStable && !implicitUnstable;
      autoCompletes = autoCompletes && !autoIncomplete;
      if (failed || implicitUnstable || autoIncomplete) violations.push_back(c.name + " " + integrator + ": " + r.outcome + (r.message.empty() ? "" : " (" + r.message + ")"));

      if (progress) {
        *progress << "stability bench: " << c.name << " " << integrator << ": " << r.outcome << ", " << r.steps << " steps to t = "
                  << number(r.tReached) << " s, E/bound " << number(r.ratio) << ", max |x| " << number(r.maxAbsX) << ", "
                  << number(r.seconds) << " s" << (r.stats.switchedAt ? ", switched at t = " + number(*r.stats.switchedAt) + " s" : "")
                  << "\n";
      }
    }
  }

  nlohmann::ordered_json summary;
  summary["bench"] = "stability";
  summary["kind"] = "summary";
  summary["size"] = options.size == StabilityBenchSize::Quick ? "quick" : "full";
  summary["cases"] = caseCount;
  summary["runs"] = runCount;
  nlohmann::ordered_json outcomes = nlohmann::ordered_json::object();
  for (const std::string& integrator : options.integrators) {
    nlohmann::ordered_json perOutcome = nlohmann::ordered_json::object();
    for (const char* outcome : {"stable", "switched_to_implicit", "unstable_detected", "budget_exhausted", "failed"}) {
      perOutcome[outcome] = counts[integrator][outcome];
    }
    outcomes[integrator] = perOutcome;
  }
  summary["outcomes"] = outcomes;
  summary["assertions"] = {{"nothing_failed", nothingFailed},
                           {"implicit_always_stable", implicitStable},
                           {"auto_completes_every_case", autoCompletes}};
  summary["violations"] = violations;
  if (const auto has = [&](const char* name) {
        return std::find(options.integrators.begin(), options.integrators.end(), name) != options.integrators.end();
      };
      has("auto") && has("rkf45") && has("implicit_bdf2")) {
    nlohmann::ordered_json perCase = nlohmann::ordered_json::object();
    double worst = 0;
    for (const auto& [name, runs] : seconds) {
      const auto& [rk, rkDone] = runs.at("rkf45");
      const auto& [bdf, bdfDone] = runs.at("implicit_bdf2");
      if (!rkDone && !bdfDone) continue;
      const bool rkFaster = rkDone && (!bdfDone || rk <= bdf);
      const double ratio = runs.at("auto").first / (rkFaster ? rk : bdf);
      perCase[name] = {{"faster", rkFaster ? "rkf45" : "implicit_bdf2"}, {"both_complete", rkDone && bdfDone}, {"ratio", ratio}};
      if (rkDone && bdfDone) worst = std::max(worst, ratio);
    }
    summary["auto_vs_faster"] = {{"target", kAutoTarget}, {"repeats", options.repeats}, {"worst_where_both_complete", worst},
                                 {"within_target", worst <= kAutoTarget}, {"cases", perCase}};
    if (progress) *progress << "stability bench: auto's time over the faster of rkf45 and implicit_bdf2, worst where both complete: " << number(worst) << "\n";
  }
  summary["seconds"] = std::chrono::duration<double>(Clock::now() - began).count();
  jsonLines << summary.dump() << '\n' << std::flush;
  if (progress) {
    *progress << "stability bench: " << caseCount << " cases, " << runCount << " runs; nothing failed: " << (nothingFailed ? "yes" : "NO")
              << ", implicit always stable: " << (implicitStable ? "yes" : "NO")
              << ", auto completes every case: " << (autoCompletes ? "yes" : "NO") << "\n";
  }
}

}  // namespace membrane::bench
