#include "membrane/bench/subdivide_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/reference/openmesh_butterfly.hpp"

namespace membrane::bench {
namespace {

using Clock = std::chrono::steady_clock;

double millisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double median(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const std::size_t m = x.size() / 2;
  return x.size() % 2 == 1 ? x[m] : 0.5 * (x[m - 1] + x[m]);
}

double minimum(const std::vector<double>& x) { return *std::min_element(x.begin(), x.end()); }

struct Timing {
  double medianMs = 0;
  double minMs = 0;
};

Timing summarise(const std::vector<double>& ms) { return {median(ms), minimum(ms)}; }

struct Differences {
  double regular = 0;  // off the corner-edge midpoints
  double all = 0;
};

Differences compare(const geometry::GridField& ours, const geometry::GridField& theirs,
                    const std::vector<unsigned char>& cornerEdgeMidpoint) {
  Differences d;
  const std::size_t components = std::size_t(ours.components());
  const auto a = ours.values();
  const auto b = theirs.values();
  for (std::size_t node = 0; node < cornerEdgeMidpoint.size(); ++node) {
    for (std::size_t k = 0; k < components; ++k) {
      const double diff = std::abs(a[node * components + k] - b[node * components + k]);
      d.all = std::max(d.all, diff);
      if (cornerEdgeMidpoint[node] == 0) d.regular = std::max(d.regular, diff);
    }
  }
  return d;
}

double checksum(const geometry::GridField& field) {
  double sum = 0;
  for (const double x : field.values()) sum += x;
  return sum;
}

// Keeps every result alive: the optimiser cannot drop work whose sum is stored here.
volatile double gSink = 0;

void validate(const SubdivideBenchOptions& options) {
  if (options.levels.empty()) throw std::invalid_argument("subdivide bench: levels is empty; give at least one level");
  for (const int level : options.levels) {
    if (level < protocol::kMinLevel || level >= protocol::kMaxLevel) {
      throw std::invalid_argument("subdivide bench: level " + std::to_string(level) +
                                  " cannot be subdivided; levels go from " + std::to_string(protocol::kMinLevel) +
                                  " to " + std::to_string(protocol::kMaxLevel - 1));
    }
  }
  if (options.repetitions < 5) {
    throw std::invalid_argument("subdivide bench: repetitions is " + std::to_string(options.repetitions) +
                                "; medians need at least 5 runs");
  }
  if (options.rules.empty()) throw std::invalid_argument("subdivide bench: rules is empty; give zorin, paper or both");
}

std::string fixed(double x, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << x;
  return s.str();
}

}  // namespace

void runSubdivideBench(const SubdivideBenchOptions& options, std::ostream& jsonLines, std::ostream* progress) {
  validate(options);
  const int repetitions = options.repetitions;

  if (progress) *progress << "subdivide bench: STREAM triad, 3 arrays of " << (options.stream.bytesPerArray >> 20) << " MiB, before each level\n";

  for (const int level : options.levels) {
    // STREAM just before the timings it is compared with: on a shared machine it varies by 2x
    // over minutes (16 to 26 GB/s within one session here).
    const StreamTriadResult stream = measureStreamTriad(options.stream);
    gSink = gSink + stream.checksum;
    if (progress) *progress << "subdivide bench: level " << level << ": STREAM triad " << fixed(stream.medianGBs, 2) << " GB/s (median)\n";
    const geometry::GridField in = geometry::spherePositions(level);
    const std::vector<unsigned char> cornerEdgeMidpoint = reference::cornerEdgeMidpoints(level);

    // OpenMesh: the mesh build and each fresh copy are not timed; the first step is a warm-up
    // whose result is the reference for the differences.
    reference::OpenMeshButterfly openMesh(in);
    openMesh.prepare();
    openMesh.subdivideOnce();
    const geometry::GridField theirs = openMesh.resultOnGrid();
    std::vector<double> openMeshMs;
    for (int k = 0; k < repetitions; ++k) {
      openMesh.prepare();
      const auto start = Clock::now();
      openMesh.subdivideOnce();
      openMeshMs.push_back(millisecondsSince(start));
    }
    const Timing openMeshTime = summarise(openMeshMs);

    for (const geometry::CornerRule rule : options.rules) {
      geometry::Subdivider subdivider(level, 3, rule);
      geometry::GridField ours(level + 1, 3);
      subdivider.apply(in, ours);  // warm-up: caches, page faults of the output
      std::vector<double> oursMs;
      for (int k = 0; k < repetitions; ++k) {
        const auto start = Clock::now();
        subdivider.apply(in, ours);
        oursMs.push_back(millisecondsSince(start));
        gSink = gSink + ours.values()[std::size_t(k) % ours.values().size()];
      }
      gSink = gSink + checksum(ours);
      const Timing oursTime = summarise(oursMs);
      const Differences diff = compare(ours, theirs, cornerEdgeMidpoint);

      const protocol::TetraGrid& fine = ours.grid();
      const std::size_t bytesMoved = (in.grid().gridNodeCount() + fine.gridNodeCount()) * 3 * sizeof(double);
      const double gbytesPerS = double(bytesMoved) / (oursTime.medianMs * 1e-3) / 1e9;
      const double speedup = openMeshTime.medianMs / oursTime.medianMs;
      const double streamRatio = gbytesPerS / stream.medianGBs;

      nlohmann::ordered_json line;
      line["bench"] = "subdivide";
      line["level_from"] = level;
      line["level_to"] = level + 1;
      line["grid_nodes_out"] = fine.gridNodeCount();
      line["distinct_nodes_out"] = fine.distinctNodeCount();
      line["corner"] = std::string(protocol::toString(rule));
      line["surface"] = "sphere";
      line["repetitions"] = repetitions;
      line["ours_ms"] = oursTime.medianMs;
      line["ours_min_ms"] = oursTime.minMs;
      line["openmesh_ms"] = openMeshTime.medianMs;
      line["openmesh_min_ms"] = openMeshTime.minMs;
      line["speedup"] = speedup;
      line["max_regular_diff"] = diff.regular;
      line["max_diff_all"] = diff.all;
      line["bytes_moved"] = bytesMoved;
      line["gbytes_per_s"] = gbytesPerS;
      line["stream_gbs"] = stream.medianGBs;
      line["stream_ratio"] = streamRatio;
      line["stores"] = subdivider.streamsOutput() ? "streaming" : "cached";
      // In cache: the input and output together fit the last-level cache, the share of it
      // Subdivider weighs its stores by.
      const bool inCache = bytesMoved <= geometry::lastLevelCacheBytes();
      line["in_cache"] = inCache;
      line["last_level_cache_bytes"] = geometry::lastLevelCacheBytes();
      // Issue 16 §3: half of STREAM out of cache, 0.6 of it in cache (issue 2's was 0.3); the
      // speedup target is meant for level 8.
      const double bandwidthTarget = inCache ? 0.6 : 0.5;
      line["targets"] = {{"speedup_ge_100", speedup >= 100.0},
                         {inCache ? "bandwidth_ge_0.6_stream" : "bandwidth_ge_0.5_stream", streamRatio >= bandwidthTarget}};
      jsonLines << line.dump() << '\n' << std::flush;

      if (progress) {
        *progress << "subdivide bench: level " << level << " -> " << level + 1 << " " << protocol::toString(rule)
                  << ": ours " << fixed(oursTime.medianMs, 3) << " ms, OpenMesh " << fixed(openMeshTime.medianMs, 1)
                  << " ms, speedup " << fixed(speedup, 1) << ", " << fixed(gbytesPerS, 2) << " GB/s ("
                  << fixed(100.0 * streamRatio, 0) << "% of STREAM), max diff " << diff.all << "\n";
      }
    }
  }
}

}  // namespace membrane::bench
