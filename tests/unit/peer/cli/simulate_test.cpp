// membrane-peer simulate, called in-process: the summary, the trace, the export, bad scenes
// and a run the guard stops.
#include "membrane/cli/commands.hpp"
#include "run_command.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace membrane::cli {
namespace {

const std::filesystem::path kSource = MEMBRANE_SOURCE_DIR;

std::filesystem::path temporary(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("membrane-simulate-" + std::to_string(::getpid()) + "-" + name);
}

std::filesystem::path writeScene(const std::string& name, const nlohmann::json& scene) {
  const auto path = temporary(name);
  std::ofstream(path) << scene.dump(2);
  return path;
}

TEST(Simulate, RunsTheBundledSceneAndTracesEveryFrame) {
  const auto trace = temporary("trace.jsonl"), mesh = temporary("end.ply");
  const CommandRun r = run({"simulate", (kSource / "scenes/poked-sphere.json").string(), "--seconds", "0.3", "--level", "5",
                            "--frame", "0.05", "--trace", trace.string(), "--export", mesh.string(), "--no-progress"});
  ASSERT_EQ(r.status, kExitOk) << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["outcome"], "completed");
  EXPECT_EQ(summary["level"], 5);
  EXPECT_EQ(summary["distinct_nodes"], 2 * 32 * 32 + 2);
  EXPECT_DOUBLE_EQ(summary["t"].get<double>(), 0.3);
  EXPECT_GT(summary["steps"].get<int>(), 0);
  EXPECT_GT(summary["max_abs_x"].get<double>(), 0.0);  // the first poke pushes from t = 0

  std::ifstream lines(trace);
  std::string line;
  int count = 0;
  double previous = -1;
  while (std::getline(lines, line)) {
    const auto frame = nlohmann::json::parse(line);
    EXPECT_GT(frame["t"].get<double>(), previous);
    previous = frame["t"].get<double>();
    ++count;
  }
  EXPECT_EQ(count, 1 + 6);  // the start and six frames
  EXPECT_GT(std::filesystem::file_size(mesh), 1000u);
  std::filesystem::remove(trace);
  std::filesystem::remove(mesh);
}

TEST(Simulate, ABadSceneNamesItsFieldAndExitsTwo) {
  const auto path = writeScene("bad.json", {{"name", "bad"},
                                            {"geometry", {{"source", "sphere"}, {"level", 4}}},
                                            {"levels", {{"physics", 4}}},
                                            {"integrator", {{"method", "rk5"}}}});
  const CommandRun r = run({"simulate", path.string(), "--seconds", "0.1"});
  EXPECT_EQ(r.status, kExitUsage);
  EXPECT_NE(r.err.find("scene.integrator.method"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
  std::filesystem::remove(path);
}

// rk4 at 0.1 s on a level-5 sphere is far past its stability limit (about 0.01 s): the guard
// stops the run, rolls back, says where, and the command exits 1.
TEST(Simulate, AnUnstableRunStopsWithTheGuardsMessage) {
  const auto path = writeScene("unstable.json",
                               {{"name", "unstable"},
                                {"geometry", {{"source", "sphere"}, {"level", 5}}},
                                {"levels", {{"physics", 5}}},
                                {"integrator", {{"method", "rk4"}, {"dt", 0.1}}},
                                {"pokes", {{{"level", 5}, {"face", 100}, {"barycentric", {0.2, 0.3, 0.5}}, {"force_n", 1.0},
                                            {"duration_s", 0.5}}}}});
  const CommandRun r = run({"simulate", path.string(), "--seconds", "5", "--no-progress"});
  EXPECT_EQ(r.status, kExitFailure) << r.out << r.err;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["outcome"], "unstable_detected");
  EXPECT_NE(summary["message"].get<std::string>().find("rolled back"), std::string::npos);
  EXPECT_NE(r.err.find("node"), std::string::npos) << r.err;

  // The same scene with "auto" finishes: the guard hands over to the implicit method.
  auto scene = nlohmann::json::parse(std::ifstream(path));
  scene["integrator"] = {{"method", "auto"}};
  std::ofstream(path) << scene.dump();
  const CommandRun a = run({"simulate", path.string(), "--seconds", "1", "--no-progress"});
  EXPECT_EQ(a.status, kExitOk) << a.err;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace membrane::cli
