#include "membrane/bench/remesh_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <iomanip>
#include <map>
#include <optional>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/geometry/surface.hpp"
#include "membrane/remesh/remesh.hpp"
#include "membrane/remesh/import.hpp"
#include "membrane/remesh/shapes.hpp"
#include "membrane/physics/integrators.hpp"
#include "membrane/remesh/sphere_lookup.hpp"
#include "membrane/remesh/sphere_map.hpp"
#include "membrane/remesh/surface_distance.hpp"
#ifdef MEMBRANE_WITH_RENDER
#include "membrane/render/raster_lookup.hpp"
#endif

namespace membrane::bench {
namespace {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const std::size_t m = x.size() / 2;
  return x.size() % 2 == 1 ? x[m] : 0.5 * (x[m - 1] + x[m]);
}

double minimum(const std::vector<double>& x) { return *std::min_element(x.begin(), x.end()); }

std::string fixed(double x, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << x;
  return s.str();
}

std::string general(double x) {
  std::ostringstream s;
  s << std::setprecision(3) << x;
  return s.str();
}

// The sweeps repeat a run while all of them together stay under this (seconds).
constexpr double kSweepBudgetSeconds = 1.0;

// The targets of issue 3, section 6.
constexpr double kPaperSizeSeconds = 0.5;
constexpr double kLargeSeconds = 5.0;
constexpr double kSmoothHausdorff = 0.01;
constexpr int kSmoothHausdorffLevel = 7;
// The targets of issue 13 (limbs, real meshes): finer at level 8, and a 50K-face input within
// 10 s at level 7.
constexpr double kFineHausdorff = 0.005;
constexpr int kFineHausdorffLevel = 8;
constexpr double kBigInputSeconds = 10.0;
constexpr std::size_t kBigInputFaces = 40000;

enum class Target { None, PaperSize, Large };

struct Input {
  std::string name;
  std::string shape;  // how it was made, for the reader of the output
  geometry::SurfaceMesh mesh;
  int level = 0;      // the case level
  Target target = Target::None;
  bool smooth = false;  // the Hausdorff target applies
  bool hard = false;    // a real mesh or a shape with limbs: issue 13's targets apply too
};

std::vector<Input> makeInputs(RemeshBenchSize size, const std::filesystem::path& realMeshes, std::ostream* progress) {
  const bool full = size == RemeshBenchSize::Full;
  std::vector<Input> inputs;
  const auto add = [&](std::string name, std::string shape, geometry::SurfaceMesh mesh, int level, Target target,
                       bool smooth) {
    inputs.push_back({std::move(name), std::move(shape), std::move(mesh), level, target, smooth, false});
  };
  const auto addHard = [&](std::string name, std::string shape, geometry::SurfaceMesh mesh, int level) {
    inputs.push_back({std::move(name), std::move(shape), std::move(mesh), level, Target::None, true, true});
  };
  if (full) {
    add("paper_size", "bentTube(36, 30)", remesh::bentTube(36, 30), 6, Target::PaperSize, false);
    add("large", "bentTube(400, 120)", remesh::bentTube(400, 120), 7, Target::Large, false);
    add("ellipsoid_10_1_1", "ellipsoid(10, 1, 1, 5)", remesh::ellipsoid(10, 1, 1, 5), 7, Target::None, true);
    add("blob", "starBlob(0.5, 5)", remesh::starBlob(0.5, 5), 7, Target::None, true);
    add("uneven_blob", "uneven(starBlob(0.5, 5), 0.3)", remesh::uneven(remesh::starBlob(0.5, 5), 0.3), 7,
        Target::None, false);
    add("bent_tube", "bentTube(48, 30)", remesh::bentTube(48, 30), 7, Target::None, false);
  } else {
    add("paper_size", "bentTube(12, 12)", remesh::bentTube(12, 12), 4, Target::PaperSize, false);
    add("large", "bentTube(48, 24)", remesh::bentTube(48, 24), 5, Target::Large, false);
    add("ellipsoid_10_1_1", "ellipsoid(10, 1, 1, 3)", remesh::ellipsoid(10, 1, 1, 3), 5, Target::None, true);
    add("blob", "starBlob(0.5, 3)", remesh::starBlob(0.5, 3), 5, Target::None, true);
    add("uneven_blob", "uneven(starBlob(0.5, 2), 0.3)", remesh::uneven(remesh::starBlob(0.5, 2), 0.3), 5,
        Target::None, false);
    add("bent_tube", "bentTube(24, 16)", remesh::bentTube(24, 16), 5, Target::None, false);
  }
  if (full) {
    addHard("dumbbell", "dumbbell(6, 0.15, 600, 48)", remesh::dumbbell(6, 0.15, 600, 48), 7);
    addHard("star", "armedStar(8, 96)", remesh::armedStar(8, 96), 7);
    addHard("hand", "hand(64)", remesh::hand(64), 7);
  } else {
    addHard("dumbbell", "dumbbell(6, 0.15, 80, 12)", remesh::dumbbell(6, 0.15, 80, 12), 5);
    addHard("star", "armedStar(8, 48)", remesh::armedStar(8, 48), 5);
    addHard("hand", "hand(32)", remesh::hand(32), 5);
  }
  // Real meshes, as a user would give them: through the importer.
  const std::vector<std::string> names = full ? std::vector<std::string>{"hand", "handle", "bear_bis", "retinal", "fandisk_large", "spool", "diplodocus"}
                                              : std::vector<std::string>{"hand", "spool"};
  if (realMeshes.empty()) {
    if (progress) *progress << "remesh bench: no real meshes (built without libcgal-demo: bash .ci/deps installs it)\n";
    return inputs;
  }
  for (const std::string& name : names) {
    const std::filesystem::path file = realMeshes / (name + ".off");
    remesh::ImportedMesh imported = remesh::importMesh(file);  // MeshError naming the file
    addHard("cgal_" + name, "libcgal-demo data/meshes/" + name + ".off", std::move(imported.mesh), full ? 7 : 5);
  }
  return inputs;
}

// Runs of remesh::remesh: at least minRuns, then more up to maxRuns while all of them
// together took less than budgetSeconds. Keeps the last result (every run gives the same).
struct TimedRemesh {
  remesh::RemeshResult result;
  std::vector<double> seconds;
  remesh::RemeshStageSeconds stages;  // medians over the runs
};

TimedRemesh timeRemesh(const Input& input, const remesh::RemeshOptions& options, int minRuns, int maxRuns,
                       double budgetSeconds) {
  std::vector<double> seconds, meshToSphere, domainToSphere, lookup;
  std::optional<remesh::RemeshResult> last;
  double total = 0;
  while (int(seconds.size()) < minRuns || (int(seconds.size()) < maxRuns && total < budgetSeconds)) {
    const auto start = Clock::now();
    try {
      last = remesh::remesh(input.mesh, options);
    } catch (const std::exception& e) {
      throw std::runtime_error("remesh bench: " + input.name + " (" + input.shape + ") at level " +
                               std::to_string(options.level) + ", fidelity " + general(options.domain.fidelity) +
                               ": " + e.what());
    }
    seconds.push_back(secondsSince(start));
    total += seconds.back();
    meshToSphere.push_back(last->seconds.meshToSphere);
    domainToSphere.push_back(last->seconds.domainToSphere);
    lookup.push_back(last->seconds.lookup);
  }
  return {std::move(*last), seconds, {median(meshToSphere), median(domainToSphere), median(lookup)}};
}

// What a result leaves: its distance to the input, area uniformity, folds on the sphere.
struct Quality {
  remesh::SurfaceDistance distance;
  double areaUniformity = 0;
  std::size_t foldedInput = 0;  // input triangles folded on the parameter sphere
  std::size_t foldedGrid = 0;   // grid triangles folded on the parameter sphere
  std::size_t folded() const { return foldedInput + foldedGrid; }
};

Quality measure(const Input& input, const remesh::RemeshResult& result, std::size_t samples) {
  Quality q;
  q.distance = remesh::surfaceDistance(input.mesh, geometry::toSurfaceMesh(result.positions), samples);
  q.areaUniformity = remesh::areaUniformity(result.positions);
  q.foldedInput = remesh::countFolded(input.mesh.triangles, result.sphereMap.points);
  const geometry::SurfaceMesh gridOnSphere = geometry::toSurfaceMesh(result.gridOnSphere);
  q.foldedGrid = remesh::countFolded(gridOnSphere.triangles, gridOnSphere.vertices);
  return q;
}

// One configuration (level, fidelity) of an input, timed and measured.
struct Measurement {
  TimedRemesh timed;
  Quality quality;
  double seconds() const { return median(timed.seconds); }
};

// The measurements of one input. Each configuration runs once: the case, the level sweep and
// the fidelity sweep share the one they have in common (fidelity 0 at the case level).
class InputRuns {
 public:
  InputRuns(const Input& input, const RemeshBenchOptions& options) : input_(input), options_(options) {}

  const Input& input() const { return input_; }

  /// At least minRuns timed runs; more, up to repetitions, while they stay under the sweep budget.
  const Measurement& get(int level, double fidelity, int minRuns) {
    const std::pair<int, double> key{level, fidelity};
    if (const auto it = done_.find(key); it != done_.end() && int(it->second.timed.seconds.size()) >= minRuns) {
      return it->second;
    }
    remesh::RemeshOptions remeshOptions;
    remeshOptions.level = level;
    remeshOptions.domain.fidelity = fidelity;
    const double budget = minRuns >= options_.repetitions ? 0.0 : kSweepBudgetSeconds;
    TimedRemesh timed = timeRemesh(input_, remeshOptions, minRuns, options_.repetitions, budget);
    const Quality quality = measure(input_, timed.result, options_.distanceSamples);
    return done_.insert_or_assign(key, Measurement{std::move(timed), quality}).first->second;
  }

 private:
  const Input& input_;
  const RemeshBenchOptions& options_;
  std::map<std::pair<int, double>, Measurement> done_;
};

#ifdef MEMBRANE_WITH_RENDER
// Largest Euclidean distance between the two fields' positions over every grid node.
double maxPositionDifference(const geometry::GridField& a, const geometry::GridField& b) {
  const auto x = a.values();
  const auto y = b.values();
  double largest = 0;
  for (std::size_t i = 0; i + 2 < x.size(); i += 3) {
    const double dx = x[i] - y[i], dy = x[i + 1] - y[i + 1], dz = x[i + 2] - y[i + 2];
    largest = std::max(largest, std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  return largest;
}
#endif

// folded_triangles and its parts; domain_folded_triangles is the domain embedding's own count.
void putFolded(Json& line, const Quality& q, const remesh::RemeshResult& result) {
  line["folded_triangles"] = q.folded();
  line["folded_input_on_sphere"] = q.foldedInput;
  line["folded_grid_on_sphere"] = q.foldedGrid;
  line["domain_folded_triangles"] = result.domain.foldedTriangles;
}

Json header(const char* kind, const Input& input) {
  Json line;
  line["bench"] = "remesh";
  line["kind"] = kind;
  line["input"] = input.name;
  return line;
}

void validate(const RemeshBenchOptions& options) {
  const auto checkLevel = [](int level, const char* what) {
    if (level < protocol::kMinLevel || level > protocol::kMaxLevel) {
      throw std::invalid_argument(std::string("remesh bench: ") + what + " " + std::to_string(level) +
                                  " is not a grid level (" + std::to_string(protocol::kMinLevel) + ".." +
                                  std::to_string(protocol::kMaxLevel) + ")");
    }
  };
  if (options.levels.empty()) throw std::invalid_argument("remesh bench: levels is empty; give at least one level");
  for (const int level : options.levels) checkLevel(level, "level");
  checkLevel(options.fidelityLevel, "fidelity level");
  if (options.fidelities.empty()) throw std::invalid_argument("remesh bench: fidelities is empty; give at least one");
  for (const double f : options.fidelities) {
    if (!(f >= 0 && f <= 1)) {
      throw std::invalid_argument("remesh bench: fidelity " + general(f) + " is outside 0..1");
    }
  }
  if (options.repetitions < 3) {
    throw std::invalid_argument("remesh bench: repetitions is " + std::to_string(options.repetitions) +
                                "; medians need at least 3 runs");
  }
  if (options.distanceSamples < 100) {
    throw std::invalid_argument("remesh bench: distanceSamples is " + std::to_string(options.distanceSamples) +
                                "; give at least 100 samples per surface");
  }
}

// kind "case"; returns the case's result for the lookup comparison.
const remesh::RemeshResult& runCase(const RemeshBenchOptions& options, InputRuns& runs, std::ostream& jsonLines,
                                      std::ostream* progress) {
  const bool full = options.size == RemeshBenchSize::Full;
  const Input& input = runs.input();
  const Measurement& m = runs.get(input.level, 0.0, options.repetitions);
  const TimedRemesh& timed = m.timed;
  const remesh::RemeshResult& result = timed.result;
  const Quality& q = m.quality;
  const double seconds = m.seconds();

  Json targets;
  targets["folded_zero"] = q.folded() == 0;
  if (input.target == Target::PaperSize) targets["seconds_lt_0.5"] = full ? Json(seconds < kPaperSizeSeconds) : Json();
  if (input.target == Target::Large) targets["seconds_lt_5"] = full ? Json(seconds < kLargeSeconds) : Json();
  if (input.smooth) {
    targets["hausdorff_le_0.01"] = full && input.level == kSmoothHausdorffLevel
                                       ? Json(q.distance.relativeHausdorff() <= kSmoothHausdorff)
                                       : Json();
  }
  const remesh::MapStretch stretch = remesh::measureStretch(input.mesh, result.sphereMap.points);
  if (input.hard) {
    targets["degree_one"] = std::abs(stretch.degree - 1) <= 1e-6;
    if (input.mesh.triangles.size() >= kBigInputFaces) {
      targets["seconds_le_10"] = full && input.level == kSmoothHausdorffLevel ? Json(seconds <= kBigInputSeconds) : Json();
    }
  }

  Json line = header("case", input);
  line["shape"] = input.shape;
  line["input_vertices"] = input.mesh.vertices.size();
  line["input_faces"] = input.mesh.triangles.size();
  line["level"] = input.level;
  line["grid_nodes"] = result.positions.grid().gridNodeCount();
  line["runs"] = timed.seconds.size();
  line["seconds"] = seconds;
  line["min_seconds"] = minimum(timed.seconds);
  line["stage_seconds"] = {{"mesh_to_sphere", timed.stages.meshToSphere},
                           {"domain_to_sphere", timed.stages.domainToSphere},
                           {"lookup", timed.stages.lookup}};
  line["path"] = std::string(remesh::toString(result.sphereMap.path));
  line["sphere_map_sweeps"] = result.sphereMap.sweeps;
  putFolded(line, q, result);
  line["hausdorff"] = q.distance.relativeHausdorff();
  line["rms_distance"] = q.distance.relativeRms();
  line["distance_samples"] = q.distance.samples;
  line["area_uniformity"] = q.areaUniformity;
  line["sphere_area_uniformity"] = result.domain.areaUniformity;
  line["l2_stretch_efficiency"] = stretch.l2Efficiency;
  line["max_stretch"] = stretch.maxStretch;
  line["map_degree"] = stretch.degree;
  line["shortest_edge"] = remesh::shortestEdge(result.positions);
  line["stable_step_s"] = physics::unitWaveStableStep(result.positions);
  line["targets"] = targets;
  jsonLines << line.dump() << '\n' << std::flush;

  if (progress) {
    *progress << "remesh bench: " << input.name << " (" << input.shape << ", " << input.mesh.vertices.size()
              << " vertices, " << input.mesh.triangles.size() << " faces) -> level " << input.level << ": "
              << fixed(seconds, 3) << " s (median of " << timed.seconds.size() << "; sphere map "
              << fixed(timed.stages.meshToSphere, 3) << ", domain " << fixed(timed.stages.domainToSphere, 3)
              << ", lookup " << fixed(timed.stages.lookup, 3) << "), path " << remesh::toString(result.sphereMap.path)
              << ", hausdorff " << general(q.distance.relativeHausdorff()) << ", rms "
              << general(q.distance.relativeRms()) << ", folded " << q.folded() << ", L2 stretch efficiency "
              << general(stretch.l2Efficiency) << ", largest stretch " << general(stretch.maxStretch) << "\n";
  }
  return result;
}

// kind "lookup": both lookup functions alone, on the case's sphere map and grid.
void runLookup(const RemeshBenchOptions& options, const Input& input, const remesh::RemeshResult& result,
               std::ostream& jsonLines, std::ostream* progress) {
  const std::vector<geometry::Vec3>& onSphere = result.sphereMap.points;
  const geometry::GridField& grid = result.gridOnSphere;

  std::vector<double> exactSeconds;
  std::optional<geometry::GridField> exact;
  for (int k = 0; k < options.repetitions; ++k) {
    const auto start = Clock::now();
    exact = remesh::lookupExact(input.mesh, onSphere, grid);
    exactSeconds.push_back(secondsSince(start));
  }
  const remesh::SurfaceDistance exactDistance =
      remesh::surfaceDistance(input.mesh, geometry::toSurfaceMesh(*exact), options.distanceSamples);

  Json line = header("lookup", input);
  line["level"] = input.level;
  line["grid_nodes"] = grid.grid().gridNodeCount();
  line["runs"] = options.repetitions;
  line["exact_seconds"] = median(exactSeconds);
  line["exact_hausdorff"] = exactDistance.relativeHausdorff();
#ifdef MEMBRANE_WITH_RENDER
  const render::RasterLookupOptions rasterOptions{};
  // A fresh function per input, so that raster_first_seconds always includes making its context.
  const remesh::LookupFunction raster = render::rasterLookupFunction(rasterOptions);
  auto start = Clock::now();
  std::optional<geometry::GridField> rastered = raster(input.mesh, onSphere, grid);
  const double firstSeconds = secondsSince(start);
  std::vector<double> rasterSeconds;
  for (int k = 0; k < options.repetitions; ++k) {
    start = Clock::now();
    rastered = raster(input.mesh, onSphere, grid);
    rasterSeconds.push_back(secondsSince(start));
  }
  const double maxDifference = maxPositionDifference(*exact, *rastered) / exactDistance.diagonal;
  const remesh::SurfaceDistance rasterDistance =
      remesh::surfaceDistance(input.mesh, geometry::toSurfaceMesh(*rastered), options.distanceSamples);
  line["raster_available"] = true;
  line["raster_width"] = rasterOptions.width;
  line["raster_height"] = rasterOptions.height;
  line["raster_seconds"] = median(rasterSeconds);
  line["raster_first_seconds"] = firstSeconds;
  line["max_difference"] = maxDifference;
  line["raster_hausdorff"] = rasterDistance.relativeHausdorff();
  line["raster_rms_distance"] = rasterDistance.relativeRms();
#else
  line["raster_available"] = false;
  for (const char* key : {"raster_width", "raster_height", "raster_seconds", "raster_first_seconds", "max_difference",
                          "raster_hausdorff", "raster_rms_distance"}) {
    line[key] = nullptr;
  }
#endif
  jsonLines << line.dump() << '\n' << std::flush;

  if (progress) {
    *progress << "remesh bench: " << input.name << " lookup at level " << input.level << ": exact "
              << fixed(median(exactSeconds), 4) << " s";
#ifdef MEMBRANE_WITH_RENDER
    *progress << ", raster " << fixed(median(rasterSeconds), 4) << " s (first " << fixed(firstSeconds, 3)
              << " s), largest difference " << general(maxDifference) << ", raster hausdorff "
              << general(rasterDistance.relativeHausdorff());
#else
    *progress << ", raster not built (MEMBRANE_WITH_RENDER=OFF)";
#endif
    *progress << "\n";
  }
}

// kind "level": the error against run time.
void runLevels(const RemeshBenchOptions& options, InputRuns& runs, std::ostream& jsonLines, std::ostream* progress) {
  const Input& input = runs.input();
  for (const int level : options.levels) {
    const Measurement& m = runs.get(level, 0.0, 1);
    const TimedRemesh& timed = m.timed;
    const Quality& q = m.quality;
    const double seconds = m.seconds();

    Json line = header("level", input);
    line["level"] = level;
    line["grid_nodes"] = timed.result.positions.grid().gridNodeCount();
    line["runs"] = timed.seconds.size();
    line["seconds"] = seconds;
    line["hausdorff"] = q.distance.relativeHausdorff();
    line["rms_distance"] = q.distance.relativeRms();
    line["area_uniformity"] = q.areaUniformity;
    putFolded(line, q, timed.result);
    line["path"] = std::string(remesh::toString(timed.result.sphereMap.path));
    if (input.hard && level == kFineHausdorffLevel) {
      line["targets"] = {{"hausdorff_le_0.005", options.size == RemeshBenchSize::Full
                                                    ? Json(q.distance.relativeHausdorff() <= kFineHausdorff)
                                                    : Json()}};
    }
    jsonLines << line.dump() << '\n' << std::flush;

    if (progress) {
      *progress << "remesh bench: " << input.name << " level " << level << ": " << fixed(seconds, 3) << " s, hausdorff "
                << general(q.distance.relativeHausdorff()) << ", rms " << general(q.distance.relativeRms())
                << ", area uniformity " << fixed(q.areaUniformity, 3) << "\n";
    }
  }
}

// kind "fidelity": the trade-off of the domain embedding between uniform areas and the input.
void runFidelity(const RemeshBenchOptions& options, InputRuns& runs, std::ostream& jsonLines, std::ostream* progress) {
  const Input& input = runs.input();
  for (const double fidelity : options.fidelities) {
    const Measurement& m = runs.get(options.fidelityLevel, fidelity, 1);
    const TimedRemesh& timed = m.timed;
    const Quality& q = m.quality;
    const double seconds = m.seconds();

    Json line = header("fidelity", input);
    line["fidelity"] = fidelity;
    line["level"] = options.fidelityLevel;
    line["runs"] = timed.seconds.size();
    line["seconds"] = seconds;
    line["hausdorff"] = q.distance.relativeHausdorff();
    line["rms_distance"] = q.distance.relativeRms();
    line["area_uniformity"] = q.areaUniformity;
    line["sphere_area_uniformity"] = timed.result.domain.areaUniformity;
    putFolded(line, q, timed.result);
    jsonLines << line.dump() << '\n' << std::flush;

    if (progress) {
      *progress << "remesh bench: " << input.name << " fidelity " << fixed(fidelity, 2) << " at level "
                << options.fidelityLevel << ": " << fixed(seconds, 3) << " s, hausdorff "
                << general(q.distance.relativeHausdorff()) << ", area uniformity " << fixed(q.areaUniformity, 3)
                << " (on the sphere " << fixed(timed.result.domain.areaUniformity, 3) << ")\n";
    }
  }
}

}  // namespace

std::filesystem::path RemeshBenchOptions::defaultRealMeshes() {
#ifdef MEMBRANE_CGAL_MESHES
  return MEMBRANE_CGAL_MESHES;
#else
  return {};
#endif
}

RemeshBenchOptions remeshBenchOptions(RemeshBenchSize size) {
  RemeshBenchOptions options;
  options.size = size;
  if (size == RemeshBenchSize::Quick) {
    options.levels = {3, 4, 5};
    options.fidelityLevel = 5;
    options.distanceSamples = 10000;
  }
  return options;
}

void runRemeshBench(const RemeshBenchOptions& options, std::ostream& jsonLines, std::ostream* progress) {
  validate(options);
  const auto start = Clock::now();
  if (progress) *progress << "remesh bench: making the inputs\n";
  const std::vector<Input> inputs = makeInputs(options.size, options.realMeshes, progress);
  for (const Input& input : inputs) {
    // An input the pipeline cannot map (a limb too thin for the Tutte fallback's precision) is
    // a measurement too: one case line saying why, then the next input.
    try {
      InputRuns runs(input, options);
      const remesh::RemeshResult& result = runCase(options, runs, jsonLines, progress);
      runLookup(options, input, result, jsonLines, progress);
      runLevels(options, runs, jsonLines, progress);
      runFidelity(options, runs, jsonLines, progress);
    } catch (const std::runtime_error& e) {
      Json line = header("case", input);
      line["shape"] = input.shape;
      line["input_vertices"] = input.mesh.vertices.size();
      line["input_faces"] = input.mesh.triangles.size();
      line["level"] = input.level;
      line["failed"] = e.what();
      jsonLines << line.dump() << '\n' << std::flush;
      if (progress) *progress << e.what() << "\n";
    }
  }
  if (progress) *progress << "remesh bench: done in " << fixed(secondsSince(start), 1) << " s\n";
}

}  // namespace membrane::bench
