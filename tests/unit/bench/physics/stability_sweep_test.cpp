// The stiff and extreme sweep (bench/physics, stability_bench.hpp) in its quick size: no run
// ends failed (a NaN or a blow-up the simulator did not catch, checked against the physical
// energy bound), the implicit methods are stable in every case, "auto" completes every case,
// and explicit methods above their stability limit are stopped, not silently wrong.
// One test runs the sweep (ctest starts a process per test); the whole sweep is the bench's.
#include "membrane/bench/stability_bench.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/geometry/vec3.hpp"

namespace membrane::bench {
namespace {

std::vector<nlohmann::json> parseLines(const std::string& text) {
  std::vector<nlohmann::json> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) lines.push_back(nlohmann::json::parse(line));
  }
  return lines;
}

TEST(StabilitySweep, QuickSweepHoldsTheIssuesThreeAssertions) {
  const StabilityBenchOptions options = stabilityBenchOptions(StabilityBenchSize::Quick);
  std::ostringstream json;
  runStabilityBench(options, json, nullptr);
  const std::vector<nlohmann::json> lines = parseLines(json.str());

  std::set<std::string> cases;
  std::map<std::string, std::map<std::string, std::string>> outcome;  // case -> integrator -> outcome
  const nlohmann::json* summary = nullptr;
  for (const nlohmann::json& line : lines) {
    ASSERT_EQ(line.at("bench"), "stability");
    if (line.at("kind") == "case") cases.insert(line.at("case").get<std::string>());
    if (line.at("kind") == "summary") summary = &line;
    if (line.at("kind") != "run") continue;
    const std::string name = line.at("case"), integrator = line.at("integrator"), result = line.at("outcome");
    outcome[name][integrator] = result;
    for (const char* field : {"steps", "energy_ratio", "max_abs_x", "seconds"}) EXPECT_TRUE(line.contains(field)) << field;
    const std::string where = name + " " + integrator + ": " + line.at("message").get<std::string>();
    EXPECT_NE(result, "failed") << where;
    if (integrator == "implicit_euler" || integrator == "implicit_trapezoid" || integrator == "implicit_bdf2") {
      EXPECT_EQ(result, "stable") << where;
    }
    if (integrator == "auto") {
      EXPECT_TRUE(result == "stable" || result == "switched_to_implicit") << where;
    }
    if (result == "stable" || result == "switched_to_implicit") {
      EXPECT_DOUBLE_EQ(line.at("t_reached").get<double>(), line.at("duration").get<double>()) << where;
      EXPECT_LE(line.at("energy_ratio").get<double>(), 10.0) << where;
    }
  }
  EXPECT_EQ(cases.size(), options.cases.size());
  for (const std::string& name : cases) EXPECT_EQ(outcome[name].size(), options.integrators.size()) << name;

  // 0.1 s is far above both explicit fixed-step methods' limit on the level-5 sphere (~0.02 s).
  EXPECT_EQ(outcome["dt_1e-1_l5"]["rk4"], "unstable_detected");
  EXPECT_EQ(outcome["dt_1e-1_l5"]["symplectic_euler"], "unstable_detected");
  for (const char* method : {"stormer_verlet", "verlet4", "nystrom4"}) {
    EXPECT_EQ(outcome["dt_1e-1_l5"][method], "unstable_detected") << method;
    EXPECT_EQ(outcome["base_l5"][method], "stable") << method;
  }
  // Stiff: rkf45's steps sit at its stability limit and auto leaves it.
  EXPECT_EQ(outcome["tension_1e6_l5"]["auto"], "switched_to_implicit");

  ASSERT_NE(summary, nullptr);
  const nlohmann::json& assertions = summary->at("assertions");
  EXPECT_TRUE(assertions.at("nothing_failed").get<bool>()) << summary->dump();
  EXPECT_TRUE(assertions.at("implicit_always_stable").get<bool>()) << summary->dump();
  EXPECT_TRUE(assertions.at("auto_completes_every_case").get<bool>()) << summary->dump();
  EXPECT_TRUE(summary->at("violations").empty());
}

// The sliver surface has the near-degenerate triangles the case is named for, and none degenerate.
TEST(StabilitySweep, SliverSurfaceHasSliversButNoDegenerateTriangle) {
  const geometry::GridField rest = sliverSurface(5);
  const auto& grid = rest.grid();
  double smallest = 180, largest = 0, smallestArea = 1;
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    using geometry::operator-;
    const geometry::Vec3 a = geometry::load(rest, t[0]), b = geometry::load(rest, t[1]), c = geometry::load(rest, t[2]);
    smallestArea = std::min(smallestArea, 0.5 * geometry::norm(geometry::cross(b - a, c - a)));
    for (int k = 0; k < 3; ++k) {
      const geometry::Vec3 o = geometry::load(rest, t[std::size_t(k)]);
      const geometry::Vec3 u = geometry::load(rest, t[std::size_t((k + 1) % 3)]) - o;
      const geometry::Vec3 v = geometry::load(rest, t[std::size_t((k + 2) % 3)]) - o;
      const double angle = std::atan2(geometry::norm(geometry::cross(u, v)), geometry::dot(u, v)) * 180 / M_PI;
      smallest = std::min(smallest, angle);
      largest = std::max(largest, angle);
    }
  }
  EXPECT_LT(smallest, 1.0);
  EXPECT_GT(largest, 179.0);
  EXPECT_GT(smallestArea, 0.0);
  EXPECT_EQ(rest.maxDuplicateMismatch(), 0.0);
}

}  // namespace
}  // namespace membrane::bench
