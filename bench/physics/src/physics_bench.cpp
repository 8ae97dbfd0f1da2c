#include "membrane/bench/physics_bench.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCore>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <ostream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/geometry/vec3.hpp"
#include "membrane/physics/integrators.hpp"
#include "membrane/physics/simulator.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/session/local_session.hpp"

namespace membrane::bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kMinBenchLevel = 3;
constexpr int kMaxBenchLevel = 9;
constexpr int kLanczosSteps = 120;
constexpr double kBatchSeconds = 1e-3;     // a timed batch of sweeps lasts at least this long
constexpr double kRepeatBelowSeconds = 0.5;  // simulations faster than this are repeated...
constexpr double kRepeatUpToSeconds = 1.5;   // ...until their runs add up to this...
constexpr int kMaxRuns = 5;                  // ...or there are this many
constexpr double kAccurate = 0.01;           // the rel_error of the level-8 target

// Bytes per distinct node (see the header).
constexpr std::size_t kSweepBytes = 3 * 8 + 6 * 8 + 8;  // 80
constexpr std::size_t kStencilBytes = 2 * 8 + 6 * 8;     // 64

// Keeps every result alive: the optimiser cannot drop work whose value is stored here.
volatile double gSink = 0;

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const std::size_t m = x.size() / 2;
  return x.size() % 2 == 1 ? x[m] : 0.5 * (x[m - 1] + x[m]);
}

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::string number(double value, const char* format = "%.3g") {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

// The median time of one call of each kernel, in ms: batches of calls lasting >= kBatchSeconds
// each, after a warm-up call; the kernels' batches take turns, so that a busy machine slows
// them alike.
std::vector<double> medianCallMs(const std::vector<std::function<void()>>& kernels, int samples) {
  std::vector<int> calls;
  for (const auto& f : kernels) {
    f();
    const auto probe = Clock::now();
    f();
    calls.push_back(std::max(1, int(std::ceil(kBatchSeconds / std::max(secondsSince(probe), 1e-9)))));
  }
  std::vector<std::vector<double>> ms(kernels.size());
  for (int s = 0; s < samples; ++s) {
    for (std::size_t j = 0; j < kernels.size(); ++j) {
      const auto start = Clock::now();
      for (int k = 0; k < calls[j]; ++k) kernels[j]();
      ms[j].push_back(secondsSince(start) * 1e3 / calls[j]);
    }
  }
  std::vector<double> medians;
  for (const auto& m : ms) medians.push_back(median(m));
  return medians;
}

struct Eigenvalue {
  double ritz = 0;   // the largest Ritz value
  double bound = 0;  // its residual bound: an eigenvalue lies within this of it
};

// The largest eigenvalue of M^-1 (K + F), by Lanczos on the symmetric S (K + F) S, S = M^-1/2,
// without reorthogonalisation (lost orthogonality only repeats converged Ritz values).
Eigenvalue largestEigenvalue(const physics::MembraneModel& model) {
  const std::size_t n = model.size();
  std::vector<double> s(n), q(n), previous(n, 0.0), w(n), z(n);
  for (std::size_t i = 0; i < n; ++i) s[i] = 1.0 / std::sqrt(model.mass()[i]);
  std::mt19937 random(11);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  double norm = 0;
  for (double& value : q) {
    value = uniform(random);
    norm += value * value;
  }
  for (double& value : q) value /= std::sqrt(norm);
  const int m = int(std::min<std::size_t>(kLanczosSteps, n));
  Eigen::VectorXd alpha(m), beta(m);
  double b = 0;
  for (int k = 0; k < m; ++k) {
    for (std::size_t i = 0; i < n; ++i) z[i] = s[i] * q[i];
    model.stiffness().apply(z, w);
    double a = 0;
    for (std::size_t i = 0; i < n; ++i) {
      w[i] = s[i] * (w[i] + model.foundationDiagonal()[i] * z[i]);
      a += w[i] * q[i];
    }
    double next = 0;
    for (std::size_t i = 0; i < n; ++i) {
      w[i] -= a * q[i] + b * previous[i];
      next += w[i] * w[i];
    }
    alpha[k] = a;
    b = std::sqrt(next);
    beta[k] = b;
    if (!(b > 0)) {
      alpha.conservativeResize(k + 1);
      beta.conservativeResize(k + 1);
      break;
    }
    previous.swap(q);
    for (std::size_t i = 0; i < n; ++i) q[i] = w[i] / b;
  }
  const Eigen::Index size = alpha.size();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> tridiagonal;
  const Eigen::VectorXd sub = beta.head(size - 1);
  tridiagonal.computeFromTridiagonal(alpha, sub, Eigen::ComputeEigenvectors);
  Eigenvalue e;
  e.ritz = tridiagonal.eigenvalues()[size - 1];
  e.bound = beta[size - 1] * std::abs(tridiagonal.eigenvectors()(size - 1, size - 1));
  return e;
}

double shortestEdge(const geometry::GridField& positions) {
  const auto& grid = positions.grid();
  double shortest = std::numeric_limits<double>::infinity();
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    for (int k = 0; k < 3; ++k) {
      using geometry::operator-;
      const geometry::Vec3 d = geometry::load(positions, t[std::size_t(k)]) - geometry::load(positions, t[std::size_t((k + 1) % 3)]);
      shortest = std::min(shortest, geometry::norm(d));
    }
  }
  return shortest;
}

bool isIntegrator(const std::string& name) {
  const auto names = physics::integratorNames();
  return std::find(names.begin(), names.end(), name) != names.end();
}

void validate(const PhysicsBenchOptions& options) {
  if (options.levels.empty()) throw std::invalid_argument("bench physics: levels is empty; give at least one of 6, 7, 8, 9");
  for (const int level : options.levels) {
    if (level < kMinBenchLevel || level > kMaxBenchLevel) {
      throw std::invalid_argument("bench physics: levels: " + std::to_string(level) + " is outside " +
                                  std::to_string(kMinBenchLevel) + " .. " + std::to_string(kMaxBenchLevel));
    }
  }
  if (options.methods.empty()) throw std::invalid_argument("bench physics: methods is empty");
  for (const PhysicsBenchMethod& m : options.methods) {
    if (!isIntegrator(m.integrator)) {
      std::string list;
      for (const std::string_view name : physics::integratorNames()) list += (list.empty() ? "" : ", ") + std::string(name);
      throw std::invalid_argument("bench physics: methods: unknown integrator \"" + m.integrator + "\" (" + list + ")");
    }
    const auto integrator = physics::makeIntegrator(m.integrator);
    const std::string where = "bench physics: methods: " + m.integrator + ": ";
    if (integrator->adaptive()) {
      if (!m.tolerance || !(*m.tolerance > 0) || m.dt || m.stableFraction) {
        throw std::invalid_argument(where + "an adaptive method needs a positive tolerance and no dt or stableFraction");
      }
    } else if (m.tolerance || (m.dt.has_value() == m.stableFraction.has_value())) {
      throw std::invalid_argument(where + "a fixed-step method needs either dt or stableFraction, and no tolerance");
    } else if ((m.dt && !(*m.dt > 0)) || (m.stableFraction && !(*m.stableFraction > 0))) {
      throw std::invalid_argument(where + "dt and stableFraction must be positive");
    } else if (m.stableFraction && integrator->implicit()) {
      throw std::invalid_argument(where + "an implicit method has no stability limit; give dt");
    }
  }
  if (!(options.duration > 0) || !std::isfinite(options.duration)) {
    throw std::invalid_argument("bench physics: duration is " + number(options.duration) + " s; it must be positive");
  }
  for (const auto& [level, duration] : options.shorterDuration) {
    if (!(duration > 0) || !std::isfinite(duration)) {
      throw std::invalid_argument("bench physics: shorterDuration at level " + std::to_string(level) + " must be positive");
    }
  }
  if (!(options.referenceTolerance > 0)) {
    throw std::invalid_argument("bench physics: referenceTolerance is " + number(options.referenceTolerance) + "; it must be positive");
  }
  if (options.sweepSamples < 5) {
    throw std::invalid_argument("bench physics: sweepSamples is " + std::to_string(options.sweepSamples) +
                                "; medians need at least 5 samples");
  }
}

std::string settingText(const PhysicsBenchMethod& m) {
  if (m.tolerance) return "tol " + number(*m.tolerance, "%g");
  if (m.stableFraction) return "dt " + number(*m.stableFraction, "%g") + " x stable";
  return "dt " + number(*m.dt, "%g") + " s";
}

struct LevelFigures {
  int level = 0;
  std::size_t gridNodes = 0, distinctNodes = 0;
  double sweepMs = 0, nsPerNode = 0, gbytesPerS = 0, eigenMs = 0, duration = 0;
  std::string durationNote;
};

struct RunFigures {
  std::string integrator, setting;
  std::optional<double> tolerance;
  double realtime = 0, relError = std::numeric_limits<double>::quiet_NaN();
  bool completed = false;
};

nlohmann::ordered_json nullable(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

}  // namespace

std::vector<PhysicsBenchMethod> physicsBenchMethods() {
  return {
      {"rkf45", 1e-4, std::nullopt, std::nullopt},
      {"rk4", std::nullopt, std::nullopt, 0.8},
      {"symplectic_euler", std::nullopt, std::nullopt, 0.8},
      {"symplectic_euler", std::nullopt, std::nullopt, 0.4},
      {"implicit_trapezoid", std::nullopt, 1e-2, std::nullopt},
      {"implicit_trapezoid", std::nullopt, 3e-2, std::nullopt},
      {"implicit_bdf2", 1e-4, std::nullopt, std::nullopt},
  };
}

PhysicsBenchOptions physicsBenchOptions(PhysicsBenchSize size) {
  PhysicsBenchOptions options;
  options.size = size;
  if (size == PhysicsBenchSize::Quick) options.levels = {6, 7};
  return options;
}

void runPhysicsBench(const PhysicsBenchOptions& options, std::ostream& jsonLines, std::ostream* progress) {
  validate(options);
  const protocol::Scene scene = protocol::loadScene(options.scene);
  if (!scene.geometry.isSphere()) {
    throw std::invalid_argument("bench physics: scene " + options.scene.string() + ": geometry.source is \"" +
                                scene.geometry.source + "\"; the bench runs the sphere only");
  }
  const physics::Material material = session::material(scene.material);

  std::vector<std::pair<int, RunFigures>> runs;
  nlohmann::ordered_json nearStream = nlohmann::ordered_json::object(), beatsEigen = nlohmann::ordered_json::object();
  nlohmann::ordered_json streamByLevel = nlohmann::ordered_json::object();

  for (const int level : options.levels) {
    // The scene's sphere, built the scene's way at this level.
    protocol::Scene atThisLevel = scene;
    atThisLevel.geometry.level = level;
    if (scene.geometry.sphereBaseLevel) atThisLevel.geometry.sphereBaseLevel = std::min(*scene.geometry.sphereBaseLevel, level);
    const geometry::GridField rest = session::sceneGeometry(atThisLevel, options.scene);
    const physics::MembraneModel model(rest, material);
    const std::size_t n = model.size();
    LevelFigures figures;
    figures.level = level;
    figures.gridNodes = rest.grid().gridNodeCount();
    figures.distinctNodes = n;
    const auto shorter = options.shorterDuration.find(level);
    figures.duration = shorter != options.shorterDuration.end() ? shorter->second : options.duration;
    figures.durationNote = shorter != options.shorterDuration.end()
                               ? number(figures.duration, "%g") + " s, not " + number(options.duration, "%g") +
                                     " s (shorterDuration): the odeint_rkf78 reference over the full time is too slow here"
                               : number(figures.duration, "%g") + " s";

    const double edge = shortestEdge(rest);
    const Eigenvalue lambda = largestEigenvalue(model);
    if (progress) {
      *progress << "physics bench: level " << level << ": " << figures.gridNodes << " grid nodes, " << n
                << " distinct; shortest edge " << number(edge, "%.4g") << " m; largest eigenvalue of M^-1 K "
                << number(lambda.ritz, "%.5g") << " 1/s^2 (omega_max " << number(std::sqrt(lambda.ritz), "%.4g") << " rad/s)\n";
    }

    // STREAM just before the sweeps it is compared with: on a shared machine it varies by 2x
    // over minutes.
    const StreamTriadResult stream = measureStreamTriad(options.stream);
    gSink = gSink + stream.checksum;
    streamByLevel[std::to_string(level)] = stream.medianGBs;

    // The sweep, the stencil alone and Eigen's product, on a smooth x and v.
    std::vector<double> x(n), v(n), a(n), y(n);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = 1e-2 * std::sin(1e-3 * double(i));
      v[i] = 1e-2 * std::cos(1e-3 * double(i));
    }
    const Eigen::SparseMatrix<double, Eigen::RowMajor> K(model.stiffnessMatrix());
    const Eigen::Map<const Eigen::VectorXd> xv(x.data(), Eigen::Index(n));
    Eigen::VectorXd yv = Eigen::VectorXd::Zero(Eigen::Index(n));
    const std::vector<double> ms = medianCallMs(
        {[&] {
           model.acceleration(x, v, {}, a);
           gSink = gSink + a[n / 2];
         },
         [&] {
           model.stiffness().apply(x, y);
           gSink = gSink + y[n / 3];
         },
         [&] {
           yv.noalias() = K * xv;
           gSink = gSink + yv[Eigen::Index(n / 4)];
         }},
        options.sweepSamples);
    figures.sweepMs = ms[0];
    const double stencilMs = ms[1];
    figures.eigenMs = ms[2];
    figures.nsPerNode = figures.sweepMs * 1e6 / double(n);
    figures.gbytesPerS = double(kSweepBytes * n) / (figures.sweepMs * 1e-3) / 1e9;
    const double eigenBytes = double(K.nonZeros()) * (8 + 4) + double(n + 1) * 4 + 2.0 * double(n) * 8;
    const double eigenGBs = eigenBytes / (figures.eigenMs * 1e-3) / 1e9;
    const double streamRatio = figures.gbytesPerS / stream.medianGBs;
    // Issue 16's targets (issue 4's were half of STREAM and ahead of Eigen).
    const bool sweepNearStream = streamRatio >= 0.7, sweepBeatsEigen = figures.eigenMs >= 1.25 * figures.sweepMs;
    nearStream[std::to_string(level)] = sweepNearStream;
    beatsEigen[std::to_string(level)] = sweepBeatsEigen;
    if (progress) {
      *progress << "physics bench: level " << level << ": sweep " << number(figures.sweepMs, "%.4g") << " ms ("
                << number(figures.nsPerNode) << " ns/node, " << number(figures.gbytesPerS) << " GB/s = "
                << number(100 * streamRatio, "%.0f") << "% of STREAM), K x alone " << number(stencilMs, "%.4g")
                << " ms, Eigen row-major K x " << number(figures.eigenMs, "%.4g") << " ms (" << number(eigenGBs)
                << " GB/s); STREAM triad " << number(stream.medianGBs) << " GB/s\n";
    }

    // The reference at t = duration.
    const BenchProblem problem{
        .name = "bench_sphere_l" + std::to_string(level),
        .description = scene.name + " at level " + std::to_string(level),
        .rest = rest,
        .material = material,
        .pokes = scene.pokes,
        .start = {std::vector<double>(n, 0.0), std::vector<double>(n, 0.0), 0.0},
        .duration = figures.duration,
        .mode = std::nullopt,
    };
    if (progress) *progress << "physics bench: level " << level << ": reference (odeint_rkf78 at " << number(options.referenceTolerance) << ") ...\n";
    const Reference reference = referenceSolution(problem, options.referenceTolerance);
    double referenceNorm = 0;
    for (const double value : reference.x) referenceNorm += value * value;
    referenceNorm = std::sqrt(referenceNorm);
    if (progress) {
      *progress << "physics bench: level " << level << ": reference over " << figures.durationNote << " took "
                << number(reference.seconds) << " s, " << reference.steps << " steps\n";
    }

    nlohmann::ordered_json line;
    line["bench"] = "physics";
    line["kind"] = "level";
    line["level"] = level;
    line["grid_nodes"] = figures.gridNodes;
    line["distinct_nodes"] = n;
    line["shortest_edge"] = edge;
    line["lambda_max"] = lambda.ritz;
    line["lambda_max_bound"] = lambda.bound;
    line["lambda_max_model"] = model.spectrum().omegaMaxSquared;
    line["omega_max"] = std::sqrt(lambda.ritz);
    line["sweep_ms"] = figures.sweepMs;
    line["ns_per_node_rhs"] = figures.nsPerNode;
    line["bytes_per_node"] = kSweepBytes;
    line["gbytes_per_s"] = figures.gbytesPerS;
    line["stencil_ms"] = stencilMs;
    line["stencil_gbytes_per_s"] = double(kStencilBytes * n) / (stencilMs * 1e-3) / 1e9;
    line["eigen_spmv_ms"] = figures.eigenMs;
    line["eigen_gbytes_per_s"] = eigenGBs;
    line["eigen_over_sweep"] = figures.eigenMs / figures.sweepMs;
    line["stream_gbs"] = stream.medianGBs;
    line["stream_best_gbs"] = stream.bestGBs;
    line["stream_ratio"] = streamRatio;
    line["duration"] = figures.duration;
    line["duration_note"] = figures.durationNote;
    line["reference"] = {{"method", reference.method},
                         {"tolerance", reference.tolerance},
                         {"seconds", reference.seconds},
                         {"steps", reference.steps}};
    line["targets"] = {{"sweep_ge_0_7_stream", sweepNearStream}, {"sweep_1_25x_eigen_spmv", sweepBeatsEigen}};
    jsonLines << line.dump() << '\n' << std::flush;

    for (const PhysicsBenchMethod& method : options.methods) {
      const auto integrator = physics::makeIntegrator(method.integrator);
      physics::SimulationSettings settings;
      settings.method = method.integrator;
      settings.stiffAuto = false;
      if (method.tolerance) settings.tolerances.absolute = settings.tolerances.relative = *method.tolerance;
      if (method.dt) settings.dt = *method.dt;
      if (method.stableFraction) settings.dt = *method.stableFraction * integrator->stableStep(model.spectrum());

      std::vector<double> wall;
      physics::RunReport report;
      physics::SimulationStats stats;
      double relError = std::numeric_limits<double>::quiet_NaN();
      double total = 0;
      while (wall.empty() || (wall.front() < kRepeatBelowSeconds && total < kRepeatUpToSeconds && int(wall.size()) < kMaxRuns)) {
        physics::Simulator sim(rest, material, settings, scene.pokes);
        const auto start = Clock::now();
        const physics::RunReport r = sim.advanceTo(figures.duration);
        wall.push_back(secondsSince(start));
        total += wall.back();
        if (wall.size() == 1) {
          report = r;
          stats = sim.stats();
          double diff = 0;
          for (std::size_t i = 0; i < n; ++i) diff += (sim.state().x[i] - reference.x[i]) * (sim.state().x[i] - reference.x[i]);
          if (r.outcome == physics::RunOutcome::Completed) relError = std::sqrt(diff) / referenceNorm;
        }
      }
      const double wallSeconds = median(wall);
      RunFigures run{method.integrator, settingText(method), method.tolerance, figures.duration / wallSeconds, relError,
                     report.outcome == physics::RunOutcome::Completed};

      nlohmann::ordered_json out;
      out["bench"] = "physics";
      out["kind"] = "run";
      out["level"] = level;
      out["integrator"] = method.integrator;
      out["setting"] = run.setting;
      out["tolerance"] = method.tolerance ? nlohmann::ordered_json(*method.tolerance) : nlohmann::ordered_json(nullptr);
      out["dt"] = settings.dt && !integrator->adaptive() ? nlohmann::ordered_json(*settings.dt) : nlohmann::ordered_json(nullptr);
      out["grid_nodes"] = figures.gridNodes;
      out["distinct_nodes"] = n;
      out["ns_per_node_rhs"] = figures.nsPerNode;
      out["gbytes_per_s"] = figures.gbytesPerS;
      out["stream_gbs"] = stream.medianGBs;
      out["eigen_spmv_ms"] = figures.eigenMs;
      out["duration"] = figures.duration;
      out["duration_note"] = figures.durationNote;
      out["wall_seconds"] = wallSeconds;
      out["min_wall_seconds"] = *std::min_element(wall.begin(), wall.end());
      out["runs"] = wall.size();
      out["realtime_factor"] = run.realtime;
      out["rel_error"] = nullable(relError);
      out["outcome"] = std::string(physics::toString(report.outcome));
      out["message"] = report.message;
      out["steps"] = stats.acceptedSteps;
      out["rejected_steps"] = stats.rejectedSteps;
      out["rhs_evals"] = stats.rhsEvaluations;
      out["factorizations"] = stats.factorizations;
      jsonLines << out.dump() << '\n' << std::flush;
      runs.emplace_back(level, run);

      if (progress) {
        *progress << "physics bench: level " << level << " " << method.integrator << " (" << run.setting << "): "
                  << number(figures.duration, "%g") << " s in " << number(wallSeconds) << " s, realtime x"
                  << number(run.realtime) << ", rel_error " << number(relError) << ", " << stats.acceptedSteps
                  << " steps, " << stats.rhsEvaluations << " rhs, " << stats.factorizations << " factorisations"
                  << (run.completed ? "" : " (" + report.message + ")") << "\n";
      }
    }
  }

  // The targets.
  nlohmann::ordered_json rkf45L7 = nullptr;
  for (const auto& [level, run] : runs) {
    if (level == 7 && run.integrator == "rkf45" && run.tolerance == 1e-4) {
      rkf45L7 = {{"realtime_factor", run.realtime}, {"met", run.completed && run.realtime >= 1}};
    }
  }
  nlohmann::ordered_json l8 = nullptr;
  if (std::find(options.levels.begin(), options.levels.end(), 8) != options.levels.end()) {
    const RunFigures* best = nullptr;
    for (const auto& [level, run] : runs) {
      if (level != 8 || !run.completed || !(run.relError <= kAccurate)) continue;
      if (!best || run.realtime > best->realtime) best = &run;
    }
    l8 = best ? nlohmann::ordered_json{{"integrator", best->integrator},
                                       {"setting", best->setting},
                                       {"realtime_factor", best->realtime},
                                       {"rel_error", best->relError},
                                       {"met", best->realtime >= 1}}
              : nlohmann::ordered_json{{"integrator", nullptr}, {"met", false}};
  }
  nlohmann::ordered_json summary;
  summary["bench"] = "physics";
  summary["kind"] = "summary";
  summary["size"] = options.size == PhysicsBenchSize::Quick ? "quick" : "full";
  summary["scene"] = options.scene.string();
  summary["stream_gbs"] = streamByLevel;
  summary["targets"] = {{"sweep_ge_0_7_stream", nearStream},
                        {"sweep_1_25x_eigen_spmv", beatsEigen},
                        {"rkf45_realtime_l7", rkf45L7},
                        {"l8_fastest_accurate", l8}};
  summary["notes"] = "one core; sweep = MembraneModel::acceleration without forces; levels whose data fit in cache "
                     "(6, 7) can exceed STREAM; l8_fastest_accurate: the level-8 run with rel_error <= 0.01 and the "
                     "highest realtime_factor";
  jsonLines << summary.dump() << '\n' << std::flush;
  if (progress) {
    *progress << "physics bench: targets: " << summary["targets"].dump() << "\n";
  }
}

}  // namespace membrane::bench
