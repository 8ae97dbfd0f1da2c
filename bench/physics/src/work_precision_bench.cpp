#include "membrane/bench/work_precision_bench.hpp"

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <optional>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/bench/bench_problems.hpp"
#include "membrane/bench/odeint_peers.hpp"
#include "membrane/physics/poke_loads.hpp"
#include "membrane/physics/simulator.hpp"

namespace membrane::bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kMaxRuns = 15;

// How an integrator's settings are chosen (see the header).
struct Method {
  std::string name;
  bool odeint = false;
  bool adaptive = false;  // settings are tolerances
  double firstDt = 0;     // fixed: the largest step; 0 = 0.9 of the stability limit
  double ratio = 3;       // fixed: between consecutive steps
};

// Ours in integratorNames() order, then the odeint peers. Fixed steps: rk4 (fourth order) down
// by sqrt(2) from its limit, stormer_verlet by 3 and verlet4 and nystrom4 by 1.8 (as odeint's
// second- and fourth-order steppers), symplectic_euler (first order) by 2.5; implicit_euler (first order)
// from 0.02 s down by 2.5, the other implicit ones (second order) from 0.1 s by 3.
std::vector<Method> every() {
  std::vector<Method> list;
  for (const std::string_view name : physics::integratorNames()) {
    const auto integrator = physics::makeIntegrator(name);
    Method m{std::string(name), false, integrator->adaptive(), 0, 2.5};
    if (!m.adaptive && integrator->implicit()) m.firstDt = name == "implicit_euler" ? 0.02 : 0.1;
    if (name == "rk4") m.ratio = std::sqrt(2.0);
    if (name == "stormer_verlet") m.ratio = 3;  // second order, as odeint's velocity_verlet
    if (name == "nystrom4" || name == "verlet4") m.ratio = 1.8;  // fourth order, as odeint's McLachlan stepper
    if (integrator->implicit() && name != "implicit_euler") m.ratio = 3;
    list.push_back(m);
  }
  for (const std::string_view peer : odeintPeerNames()) list.push_back({std::string(peer), true, true, 0, 0});
  // Odeint's second-order steppers at fixed steps from 0.9 of their limit: velocity_verlet
  // (second order) down by 3, the fourth-order McLachlan stepper by 1.8 (each span about five
  // decades of error over six steps).
  for (const std::string_view peer : odeintFixedStepPeerNames()) {
    list.push_back({std::string(peer), true, false, 0, peer == "odeint_velocity_verlet" ? 3.0 : 1.8});
  }
  return list;
}

// every(), or those of it named (invalid_argument for a name it does not have).
std::vector<Method> methods(const std::vector<std::string>& only) {
  std::vector<Method> list = every();
  if (only.empty()) return list;
  std::vector<Method> chosen;
  for (const std::string& name : only) {
    const auto found = std::find_if(list.begin(), list.end(), [&](const Method& m) { return m.name == name; });
    if (found == list.end()) {
      std::string known;
      for (const Method& m : list) known += (known.empty() ? "" : ", ") + m.name;
      throw std::invalid_argument("bench work-precision: integrators: \"" + name + "\" is not one (" + known + ")");
    }
    chosen.push_back(*found);
  }
  return chosen;
}

struct Point {
  std::string problem;
  int level = 0;
  std::size_t nodes = 0;
  std::string integrator;
  bool odeint = false;
  bool adaptive = false;
  double setting = 0;
  double seconds = 0, minSeconds = 0;
  int runs = 0;
  std::size_t steps = 0, rejected = 0, rhs = 0, factorizations = 0;
  double maxError = 0, rmsError = 0;
  std::string outcome = "completed";
  std::string message;

  bool completed() const { return outcome == "completed"; }
};

struct Run {
  double seconds = 0;
  std::vector<double> x;
  std::size_t steps = 0, rejected = 0, rhs = 0, factorizations = 0;
  std::string outcome = "completed";
  std::string message;
};

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const std::size_t m = x.size() / 2;
  return x.size() % 2 == 1 ? x[m] : 0.5 * (x[m - 1] + x[m]);
}

std::string number(double x, int digits = 3) {
  std::ostringstream s;
  s << std::setprecision(digits) << x;
  return s.str();
}

Run runOurs(const BenchProblem& problem, const Method& method, double setting) {
  physics::SimulationSettings settings;
  settings.method = method.name;
  settings.stiffAuto = false;
  if (method.adaptive) {
    settings.tolerances.absolute = setting;
    settings.tolerances.relative = setting;
    settings.dt = kFirstStep;  // the first step
  } else {
    settings.dt = setting;
  }
  physics::Simulator simulator(problem.rest, problem.material, settings, problem.pokes);
  simulator.setState(problem.start);

  Run run;
  const auto start = Clock::now();
  const physics::RunReport report = simulator.advanceTo(problem.start.t + problem.duration);
  run.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const physics::SimulationStats& stats = simulator.stats();
  run.steps = stats.acceptedSteps;
  run.rejected = stats.rejectedSteps;
  run.rhs = stats.rhsEvaluations;
  run.factorizations = stats.factorizations;
  run.outcome = std::string(physics::toString(report.outcome));
  run.message = report.message;
  run.x = simulator.state().x;
  return run;
}

Run runOdeint(const BenchProblem& problem, const physics::MembraneModel& model, const physics::PokeLoads& loads,
              const Method& method, double setting) {
  physics::Tolerances tolerances;
  tolerances.absolute = setting;
  tolerances.relative = setting;
  const double end = problem.start.t + problem.duration;
  OdeintRun result = method.adaptive ? runOdeintPeer(method.name, model, loads, problem.start, end, tolerances, kFirstStep)
                                     : runOdeintFixedStepPeer(method.name, model, loads, problem.start, end, setting);
  Run run;
  run.seconds = result.seconds;
  run.steps = result.acceptedSteps;
  run.rejected = result.rejectedSteps;
  run.rhs = result.rhsEvaluations;
  run.x = std::move(result.x);
  return run;
}

// The settings of one method on one problem: tolerances, or fixed steps from the largest down.
std::vector<double> settingsOf(const Method& method, const WorkPrecisionOptions& options,
                               const physics::MembraneModel& model) {
  if (method.adaptive) return options.tolerances;
  double dt = method.firstDt;
  if (dt == 0) {
    dt = 0.9 * (method.odeint ? odeintFixedStepStableStep(method.name, model)
                              : physics::makeIntegrator(method.name)->stableStep(model.spectrum()));
  }
  std::vector<double> steps;
  for (int k = 0; k < options.fixedSteps; ++k) {
    steps.push_back(dt);
    dt /= method.ratio;
  }
  return steps;
}

template <class RunOnce>
Point measure(const BenchProblem& problem, const Method& method, double setting, const std::vector<double>& reference,
              const WorkPrecisionOptions& options, RunOnce&& runOnce) {
  Point point;
  point.problem = problem.name;
  point.level = problem.level();
  point.nodes = problem.nodes();
  point.integrator = method.name;
  point.odeint = method.odeint;
  point.adaptive = method.adaptive;
  point.setting = setting;

  Run first;
  try {
    first = runOnce();
  } catch (const std::runtime_error& e) {
    point.outcome = "failed";
    point.message = e.what();
    point.runs = 1;
    return point;
  }
  // A fast point runs at least `repetitions` times, and on until its runs add up to
  // repeatBelowSeconds (at most kMaxRuns): a millisecond's median on a shared machine needs them.
  std::vector<double> seconds{first.seconds};
  double total = first.seconds;
  if (first.outcome == "completed" && first.seconds < options.repeatBelowSeconds) {
    while (int(seconds.size()) < options.repetitions ||
           (total < options.repeatBelowSeconds && int(seconds.size()) < kMaxRuns)) {
      seconds.push_back(runOnce().seconds);
      total += seconds.back();
    }
  }
  point.seconds = median(seconds);
  point.minSeconds = *std::min_element(seconds.begin(), seconds.end());
  point.runs = int(seconds.size());
  point.steps = first.steps;
  point.rejected = first.rejected;
  point.rhs = first.rhs;
  point.factorizations = first.factorizations;
  point.outcome = first.outcome;
  point.message = first.message;

  double sum = 0;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    const double e = std::abs(first.x[i] - reference[i]);
    point.maxError = std::max(point.maxError, e);
    sum += e * e;
  }
  point.rmsError = std::sqrt(sum / double(reference.size()));
  if (!std::isfinite(point.maxError)) {
    point.maxError = point.rmsError = std::numeric_limits<double>::infinity();
  }
  return point;
}

// JSON has no infinity: a non-finite number is written as null.
nlohmann::ordered_json finiteOrNull(double x) { return std::isfinite(x) ? nlohmann::ordered_json(x) : nullptr; }

nlohmann::ordered_json toJson(const Point& p) {
  nlohmann::ordered_json line;
  line["bench"] = "work_precision";
  line["kind"] = "point";
  line["problem"] = p.problem;
  line["level"] = p.level;
  line["nodes"] = p.nodes;
  line["integrator"] = p.integrator;
  line["family"] = p.odeint ? "odeint" : "ours";
  line["control"] = p.adaptive ? "tolerance" : "dt";
  line["tolerance_or_dt"] = p.setting;
  line["seconds"] = p.seconds;
  line["min_seconds"] = p.minSeconds;
  line["runs"] = p.runs;
  line["steps"] = p.steps;
  line["rejected_steps"] = p.rejected;
  line["rhs_evals"] = p.rhs;
  line["factorizations"] = p.factorizations;
  line["max_error"] = p.completed() ? finiteOrNull(p.maxError) : nullptr;
  line["rms_error"] = p.completed() ? finiteOrNull(p.rmsError) : nullptr;
  line["outcome"] = p.outcome;
  line["message"] = p.message;
  return line;
}

nlohmann::ordered_json problemLine(const BenchProblem& problem, const Reference& reference,
                                   const physics::MembraneModel& model) {
  nlohmann::ordered_json line;
  line["bench"] = "work_precision";
  line["kind"] = "problem";
  line["problem"] = problem.name;
  line["level"] = problem.level();
  line["nodes"] = problem.nodes();
  line["description"] = problem.description;
  line["duration"] = problem.duration;
  line["material"] = {{"tension", problem.material.tension},
                      {"density", problem.material.density},
                      {"damping", problem.material.damping},
                      {"foundation", problem.material.foundation}};
  line["foundation_note"] = problem.material.foundation == 0
                                ? "no elastic foundation: the zero mode (uniform inflation) is free"
                                : "elastic foundation on";
  line["reference"] = {{"method", reference.method},
                       {"tolerance", reference.tolerance},
                       {"seconds", reference.seconds},
                       {"steps", reference.steps}};
  if (problem.mode) {
    // The spatial error, apart from the integrators': on the unit sphere the lowest l = 2 mode's
    // continuous eigenvalue is T l (l + 1) / (rho R^2).
    const double continuous = problem.material.tension * 6.0 / problem.material.density;
    line["mode"] = {{"index", problem.mode->index},
                    {"lambda", problem.mode->lambda},
                    {"residual", problem.mode->residual},
                    {"continuous_lambda_l2", continuous},
                    {"spatial_error", (problem.mode->lambda - continuous) / continuous}};
  } else {
    line["mode"] = nullptr;
  }
  line["omega_max"] = std::sqrt(model.spectrum().omegaMaxSquared);
  nlohmann::ordered_json stable;
  for (const char* name : {"rk4", "symplectic_euler", "stormer_verlet", "verlet4", "nystrom4", "rkf45"}) {
    stable[name] = physics::makeIntegrator(name)->stableStep(model.spectrum());
  }
  for (const std::string_view peer : odeintFixedStepPeerNames()) stable[std::string(peer)] = odeintFixedStepStableStep(peer, model);
  line["stable_dt"] = stable;
  line["explicit_note"] =
      "rk4, symplectic_euler, stormer_verlet, verlet4, nystrom4 and odeint's velocity_verlet and mclachlan_sb3a run "
      "only at "
      "fixed steps of at most 0.9 of stable_dt: above it they blow up";
  line["damping_note"] =
      "ours (but stormer_verlet, verlet4 and nystrom4) and odeint's Runge-Kutta steppers take the damping in the "
      "right-hand side; stormer_verlet, verlet4, nystrom4, odeint_velocity_verlet and odeint_mclachlan_sb3a integrate the undamped "
      "system of u = exp(c t / 2) x (c = damping / density, the same at every node), exact, with the poke's factor "
      "exp(c t / 2) read at each stage's time (ours: a step at a time, u = x at its start; odeint's: from the "
      "start of the run)";
  return line;
}

// The fastest completed point of the family with max_error <= level.
const Point* fastest(const std::vector<Point>& points, bool odeint, double level) {
  const Point* best = nullptr;
  for (const Point& p : points) {
    if (p.odeint != odeint || !p.completed() || !(p.maxError <= level)) continue;
    if (!best || p.seconds < best->seconds) best = &p;
  }
  return best;
}

// What one integrator needs to reach an error level.
struct Estimate {
  std::string integrator;
  double seconds = 0;
  double setting = 0;
  double maxError = 0;
  bool interpolated = false;
};

// Along one integrator's completed points sorted by max_error, log seconds (and log setting)
// piecewise linear in log max_error, between the two points that bracket the level; never past
// its most accurate point. A measured point with max_error <= level counts where it is faster.
std::optional<Estimate> estimate(std::vector<const Point*> line, double level) {
  std::sort(line.begin(), line.end(), [](const Point* a, const Point* b) { return a->maxError < b->maxError; });
  std::optional<Estimate> best;
  for (const Point* p : line) {
    if (p->maxError <= level && (!best || p->seconds < best->seconds)) {
      best = Estimate{p->integrator, p->seconds, p->setting, p->maxError, false};
    }
  }
  for (std::size_t k = 0; k + 1 < line.size(); ++k) {
    const Point& below = *line[k];
    const Point& above = *line[k + 1];
    if (!(below.maxError <= level && above.maxError > level && below.maxError > 0)) continue;
    const double t = std::log(level / below.maxError) / std::log(above.maxError / below.maxError);
    const double seconds = below.seconds * std::pow(above.seconds / below.seconds, t);
    const double setting = below.setting * std::pow(above.setting / below.setting, t);
    if (!best || seconds < best->seconds) best = Estimate{below.integrator, seconds, setting, level, true};
  }
  return best;
}

// The best estimate over the family's integrators.
std::optional<Estimate> bestEstimate(const std::vector<Point>& points, bool odeint, double level) {
  std::vector<std::string> integrators;
  for (const Point& p : points) {
    if (p.odeint == odeint && std::find(integrators.begin(), integrators.end(), p.integrator) == integrators.end()) {
      integrators.push_back(p.integrator);
    }
  }
  std::optional<Estimate> best;
  for (const std::string& name : integrators) {
    std::vector<const Point*> line;
    for (const Point& p : points) {
      if (p.integrator == name && p.completed() && std::isfinite(p.maxError)) line.push_back(&p);
    }
    const std::optional<Estimate> e = estimate(line, level);
    if (e && (!best || e->seconds < best->seconds)) best = e;
  }
  return best;
}

nlohmann::ordered_json targetMet(bool ours, bool theirs, double oursSeconds, double theirSeconds) {
  if (ours && theirs) return oursSeconds <= theirSeconds;
  if (ours || theirs) return ours;
  return nullptr;
}

nlohmann::ordered_json summaryLine(const std::string& problem, double level, const std::vector<Point>& points) {
  const std::optional<Estimate> ours = bestEstimate(points, false, level);
  const std::optional<Estimate> theirs = bestEstimate(points, true, level);
  const Point* oursPoint = fastest(points, false, level);
  const Point* theirPoint = fastest(points, true, level);
  nlohmann::ordered_json line;
  line["bench"] = "work_precision";
  line["kind"] = "summary";
  line["problem"] = problem;
  line["error_level"] = level;
  line["criterion"] =
      "interpolated: log seconds piecewise linear in log max_error along each integrator's points sorted by "
      "max_error, between the two that bracket the level (no extrapolation), or a measured point with max_error <= "
      "error_level where faster; the *_point_* fields and target_met_points take measured points only";
  auto side = [&](const std::string& k, const std::optional<Estimate>& e) {
    line[k + "_integrator"] = e ? nlohmann::ordered_json(e->integrator) : nullptr;
    line[k + "_tolerance_or_dt"] = e ? nlohmann::ordered_json(e->setting) : nullptr;
    line[k + "_seconds"] = e ? nlohmann::ordered_json(e->seconds) : nullptr;
    line[k + "_max_error"] = e ? nlohmann::ordered_json(e->maxError) : nullptr;
    line[k + "_interpolated"] = e ? nlohmann::ordered_json(e->interpolated) : nullptr;
  };
  side("ours", ours);
  side("odeint", theirs);
  line["speedup"] = ours && theirs ? nlohmann::ordered_json(theirs->seconds / ours->seconds) : nullptr;
  line["target_met"] = targetMet(ours.has_value(), theirs.has_value(), ours ? ours->seconds : 0,
                                 theirs ? theirs->seconds : 0);
  // Issue 16's bar: ours at least 1.5 times as fast.
  line["target_1_5x"] = targetMet(ours.has_value(), theirs.has_value(), ours ? 1.5 * ours->seconds : 0,
                                  theirs ? theirs->seconds : 0);
  auto pointSide = [&](const std::string& k, const Point* p) {
    line[k + "_point_integrator"] = p ? nlohmann::ordered_json(p->integrator) : nullptr;
    line[k + "_point_tolerance_or_dt"] = p ? nlohmann::ordered_json(p->setting) : nullptr;
    line[k + "_point_seconds"] = p ? nlohmann::ordered_json(p->seconds) : nullptr;
    line[k + "_point_max_error"] = p ? nlohmann::ordered_json(p->maxError) : nullptr;
  };
  pointSide("ours", oursPoint);
  pointSide("odeint", theirPoint);
  line["point_speedup"] =
      oursPoint && theirPoint ? nlohmann::ordered_json(theirPoint->seconds / oursPoint->seconds) : nullptr;
  line["target_met_points"] = targetMet(oursPoint != nullptr, theirPoint != nullptr, oursPoint ? oursPoint->seconds : 0,
                                        theirPoint ? theirPoint->seconds : 0);
  return line;
}

void writeCsv(const std::string& path, const std::vector<Point>& points) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("bench work-precision: cannot write the CSV file " + path);
  out << "problem,level,nodes,integrator,family,control,tolerance_or_dt,seconds,min_seconds,runs,steps,rejected_steps,rhs_evals,"
         "factorizations,max_error,rms_error,outcome\n";
  out << std::setprecision(10);
  for (const Point& p : points) {
    out << p.problem << ',' << p.level << ',' << p.nodes << ',' << p.integrator << ',' << (p.odeint ? "odeint" : "ours")
        << ',' << (p.adaptive ? "tolerance" : "dt") << ',' << p.setting << ',' << p.seconds << ',' << p.minSeconds << ',' << p.runs << ','
        << p.steps << ',' << p.rejected << ',' << p.rhs << ',' << p.factorizations << ',';
    if (p.completed() && std::isfinite(p.maxError)) out << p.maxError << ',' << p.rmsError;
    else out << ',';
    out << ',' << p.outcome << '\n';
  }
  if (!out.flush()) throw std::runtime_error("bench work-precision: writing the CSV file " + path + " failed");
}

// A string for gnuplot's single quotes ('' is a quote) or the shell's ('\'' is one).
std::string gnuplotQuoted(const std::string& s) {
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string shellQuoted(const std::string& s) {
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string gnuplotScript(const std::string& pngPath, const std::vector<std::string>& problems,
                          const std::vector<Point>& points, const std::vector<Method>& list) {
  static constexpr std::array<const char*, 9> kColours = {"#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#e377c2",
                                                          "#17becf", "#d62728", "#ff7f0e", "#7f7f7f"};
  const int panels = int(problems.size());
  const int columns = std::min(panels, 3);
  const int rows = (panels + columns - 1) / columns;
  std::ostringstream s;
  s << std::setprecision(10);
  s << "# membrane-bench work-precision: max error at the final time against run time.\n";
  // The data first: one block per problem and integrator, seconds then max error.
  for (int pi = 0; pi < panels; ++pi) {
    for (std::size_t mi = 0; mi < list.size(); ++mi) {
      std::vector<const Point*> line;
      for (const Point& p : points) {
        if (p.problem == problems[std::size_t(pi)] && p.integrator == list[mi].name && p.completed() &&
            std::isfinite(p.maxError) && p.maxError > 0 && p.seconds > 0) {
          line.push_back(&p);
        }
      }
      std::sort(line.begin(), line.end(), [](const Point* a, const Point* b) { return a->setting > b->setting; });
      s << "$d" << pi << "_" << mi << " << EOD\n";
      for (const Point* p : line) s << p->seconds << ' ' << p->maxError << '\n';
      if (line.empty()) s << "NaN NaN\n";
      s << "EOD\n";
    }
  }
  s << "set terminal pngcairo size " << 760 * columns << "," << 500 * rows << " font ',10'\n";
  s << "set output " << gnuplotQuoted(pngPath) << "\n";
  s << "set multiplot layout " << rows << "," << columns
    << " title 'work-precision: max error at the final time against run time (ours solid, Boost.Odeint dashed)' noenhanced\n";
  s << "set logscale xy\nset format x '10^{%L}'\nset format y '10^{%L}'\nset grid\n";
  s << "set xlabel 'seconds (median of the runs)'\nset ylabel 'max error (m)'\n";
  s << "set key outside right top vertical font ',8' noenhanced\n";
  for (int pi = 0; pi < panels; ++pi) {
    std::size_t nodes = 0;
    for (const Point& p : points) {
      if (p.problem == problems[std::size_t(pi)]) nodes = p.nodes;
    }
    s << "set title " << gnuplotQuoted(problems[std::size_t(pi)] + " (" + std::to_string(nodes) + " nodes)")
      << " noenhanced\n";
    s << "plot ";
    for (std::size_t mi = 0; mi < list.size(); ++mi) {
      if (mi > 0) s << ", \\\n     ";
      s << "$d" << pi << "_" << mi << " using 1:2 with linespoints lw 2 pt 7 ps 0.7 lc rgb '"
        << kColours[mi % kColours.size()] << "' dt " << (list[mi].odeint ? 2 : 1) << " title "
        << gnuplotQuoted(list[mi].name);
    }
    s << "\n";
  }
  s << "unset multiplot\n";
  return s.str();
}

std::string scriptPathOf(const std::string& pngPath) {
  std::filesystem::path path(pngPath);
  path.replace_extension(".gp");
  return path.string();
}

// Before the run, so that a bad path fails in a second rather than after minutes.
void checkWritable(const std::string& path, const char* what) {
  const bool existed = std::filesystem::exists(path);
  if (!std::ofstream(path, std::ios::app)) {
    throw std::runtime_error(std::string("bench work-precision ") + what + ": cannot write " + path);
  }
  if (!existed) std::filesystem::remove(path);
}

void writePlot(const std::string& pngPath, const std::vector<std::string>& problems, const std::vector<Point>& points,
               const std::vector<Method>& list) {
  const std::string script = scriptPathOf(pngPath);
  {
    std::ofstream out(script);
    if (!out) throw std::runtime_error("bench work-precision --plot: cannot write the gnuplot script " + script);
    out << gnuplotScript(pngPath, problems, points, list);
    if (!out.flush()) throw std::runtime_error("bench work-precision --plot: writing " + script + " failed");
  }
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
    throw std::runtime_error("bench work-precision --plot: gnuplot is not installed (Debian: apt-get install "
                             "gnuplot-nox); the script is at " + script + ", run it with gnuplot to draw " + pngPath);
  }
  const std::string command = "gnuplot " + shellQuoted(script) + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) throw std::runtime_error("bench work-precision --plot: cannot start gnuplot");
  std::string output;
  std::array<char, 512> buffer{};
  while (std::fgets(buffer.data(), int(buffer.size()), pipe)) output += buffer.data();
  const int status = pclose(pipe);
  if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error("bench work-precision --plot: gnuplot failed on " + script + ": " + output);
  }
}

void validate(const WorkPrecisionOptions& options) {
  if (options.problems.empty()) {
    throw std::invalid_argument("bench work-precision: problems is empty; give mode_l6, mode_l7, poked_blob or others");
  }
  for (const std::string& name : options.problems) {
    if (!isBenchProblem(name)) {
      throw std::invalid_argument("bench work-precision: problems: \"" + name +
                                  "\" is not a problem (mode_l<level>, poked_blob, poked_blob_l<level>; levels " +
                                  std::to_string(kMinProblemLevel) + " .. " + std::to_string(kMaxProblemLevel) + ")");
    }
  }
  if (options.tolerances.size() < 5) {
    throw std::invalid_argument("bench work-precision: tolerances has " + std::to_string(options.tolerances.size()) +
                                " values; a work-precision line needs at least 5");
  }
  for (const double tol : options.tolerances) {
    if (!(tol > 0 && tol <= 0.1)) {
      throw std::invalid_argument("bench work-precision: tolerances: " + number(tol) + " is not in (0, 0.1]");
    }
  }
  if (options.fixedSteps < 5) {
    throw std::invalid_argument("bench work-precision: fixedSteps is " + std::to_string(options.fixedSteps) +
                                "; a work-precision line needs at least 5 steps");
  }
  if (options.errorLevels.empty()) {
    throw std::invalid_argument("bench work-precision: errorLevels is empty; give the levels to summarise at");
  }
  for (const double level : options.errorLevels) {
    if (!(level > 0) || !std::isfinite(level)) {
      throw std::invalid_argument("bench work-precision: errorLevels: " + number(level) + " is not positive");
    }
  }
  if (options.repetitions < 3) {
    throw std::invalid_argument("bench work-precision: repetitions is " + std::to_string(options.repetitions) +
                                "; a median needs at least 3 runs");
  }
  if (!(options.repeatBelowSeconds >= 0)) {
    throw std::invalid_argument("bench work-precision: repeatBelowSeconds must not be negative, got " +
                                number(options.repeatBelowSeconds));
  }
}

}  // namespace

WorkPrecisionOptions workPrecisionOptions(WorkPrecisionSize size) {
  WorkPrecisionOptions options;
  if (size == WorkPrecisionSize::Quick) {
    options.problems = {"mode_l5", "poked_blob_l5"};
  }
  return options;
}

void runWorkPrecisionBench(const WorkPrecisionOptions& options, std::ostream& jsonLines, std::ostream* progress) {
  validate(options);
  if (options.csvPath) checkWritable(*options.csvPath, "--csv");
  if (options.plotPath) {
    checkWritable(scriptPathOf(*options.plotPath), "--plot");
    checkWritable(*options.plotPath, "--plot");
  }
  const std::vector<Method> list = methods(options.integrators);
  std::vector<Point> all;
  std::vector<std::string> names;  // as built (poked_blob_l6 is poked_blob)

  for (const std::string& name : options.problems) {
    const auto built = Clock::now();
    const BenchProblem problem = benchProblem(name);
    names.push_back(problem.name);
    const double buildSeconds = std::chrono::duration<double>(Clock::now() - built).count();
    if (progress) {
      *progress << "work-precision: " << problem.name << ": " << problem.nodes() << " nodes, built in "
                << number(buildSeconds) << " s; " << problem.description << "\n";
    }
    const Reference reference = referenceSolution(problem);
    if (progress) {
      if (reference.method == "exact_mode") {
        *progress << "work-precision: " << problem.name << ": reference exact (a(t) u, lambda "
                  << number(problem.mode->lambda, 8) << " 1/s^2, mode residual " << number(problem.mode->residual)
                  << ")\n";
      } else {
        *progress << "work-precision: " << problem.name << ": reference " << reference.method << " at abs = rel = "
                  << number(reference.tolerance) << ": " << number(reference.seconds) << " s, " << reference.steps
                  << " steps\n";
      }
    }
    const physics::MembraneModel model(problem.rest, problem.material);
    const physics::PokeLoads loads(problem.rest, problem.pokes);
    jsonLines << problemLine(problem, reference, model).dump() << '\n' << std::flush;

    std::vector<Point> points;
    for (const Method& method : list) {
      for (const double setting : settingsOf(method, options, model)) {
        Point point = method.odeint
                           ? measure(problem, method, setting, reference.x, options,
                                     [&] { return runOdeint(problem, model, loads, method, setting); })
                           : measure(problem, method, setting, reference.x, options,
                                     [&] { return runOurs(problem, method, setting); });
        jsonLines << toJson(point).dump() << '\n' << std::flush;
        if (progress) {
          *progress << "work-precision: " << problem.name << " " << point.integrator << " "
                    << (point.adaptive ? "tol " : "dt ") << number(point.setting) << ": ";
          if (point.completed()) {
            *progress << number(point.seconds) << " s (" << point.runs << (point.runs == 1 ? " run" : " runs") << "), "
                      << point.steps << " steps, " << point.rejected << " rejected, " << point.rhs
                      << " rhs evaluations, max error " << number(point.maxError) << "\n";
          } else {
            *progress << point.outcome << ": " << point.message << "\n";
          }
        }
        points.push_back(std::move(point));
      }
    }

    for (const double level : options.errorLevels) {
      const nlohmann::ordered_json line = summaryLine(problem.name, level, points);
      jsonLines << line.dump() << '\n' << std::flush;
      if (progress) {
        *progress << "work-precision: " << problem.name << " at max error <= " << number(level) << ": ours ";
        if (line["ours_integrator"].is_null()) *progress << "none";
        else *progress << line["ours_integrator"].get<std::string>() << " " << number(line["ours_seconds"].get<double>()) << " s";
        *progress << ", odeint ";
        if (line["odeint_integrator"].is_null()) *progress << "none";
        else *progress << line["odeint_integrator"].get<std::string>() << " " << number(line["odeint_seconds"].get<double>()) << " s";
        if (!line["speedup"].is_null()) *progress << ", speedup " << number(line["speedup"].get<double>());
        *progress << (line["target_met"].is_null() ? "" : line["target_met"].get<bool>() ? ", target met" : ", target missed");
        if (!line["point_speedup"].is_null()) {
          *progress << " (measured points only: " << line["ours_point_integrator"].get<std::string>() << " against "
                    << line["odeint_point_integrator"].get<std::string>() << ", speedup "
                    << number(line["point_speedup"].get<double>()) << ")";
        }
        *progress << "\n";
      }
    }
    all.insert(all.end(), std::make_move_iterator(points.begin()), std::make_move_iterator(points.end()));
  }

  if (options.csvPath) writeCsv(*options.csvPath, all);
  if (options.plotPath) writePlot(*options.plotPath, names, all, list);
}

}  // namespace membrane::bench
