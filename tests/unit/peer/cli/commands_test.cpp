// membrane-peer's command line, called in-process: exit statuses, messages, output.
#include "membrane/cli/commands.hpp"
#include "run_command.hpp"
#include "membrane/protocol/mgrid.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace membrane::cli {
namespace {

TEST(PeerCommand, HelpListsTheCommands) {
  const CommandRun r = run({"--help"});
  EXPECT_EQ(r.status, kExitOk);
  EXPECT_NE(r.out.find("sphere"), std::string::npos) << r.out;
  const CommandRun s = run({"sphere", "--help"});
  EXPECT_EQ(s.status, kExitOk);
  EXPECT_NE(s.out.find("--corner"), std::string::npos) << s.out;
}

TEST(PeerCommand, BadUsageExitsTwoWithAMessage) {
  for (const auto& args : std::vector<std::vector<std::string>>{
           {}, {"nonsense"}, {"sphere", "--level", "0"}, {"sphere", "--level", "12"}, {"sphere", "--corner", "loop"},
           {"sphere", "--level", "5", "--to", "4"}, {"sphere", "--level", "abc"}, {"sphere", "-o", "x.stl"}}) {
    const CommandRun r = run(args);
    EXPECT_EQ(r.status, kExitUsage) << "args: " << ::testing::PrintToString(args);
    EXPECT_FALSE(r.err.empty()) << "no message for " << ::testing::PrintToString(args);
  }
}

// A variable a script left unset reaches join as --session "" : refused before any connection,
// naming the option, not as "session  not found" from the coordinator. (CLI11 itself refuses
// --session= with nothing after the equals sign.)
TEST(PeerCommand, JoinRefusesAnEmptySessionOrToken) {
  for (const auto& [args, option] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"join", "--coordinator", "http://127.0.0.1:9", "--session", "", "--token", "t"}, "--session"},
           {{"join", "--coordinator", "http://127.0.0.1:9", "--session", "0123456789abcdef", "--token", ""}, "--token"}}) {
    const CommandRun r = run(args);
    EXPECT_EQ(r.status, kExitUsage) << ::testing::PrintToString(args);
    EXPECT_NE(r.err.find(option + ": is empty"), std::string::npos) << r.err;
  }
}

TEST(PeerCommand, SpherePrintsOneRowPerLevelAndWritesTheMesh) {
  const auto path = std::filesystem::temp_directory_path() / ("membrane-cli-test-" + std::to_string(::getpid()) + ".ply");
  const CommandRun r = run({"sphere", "--level", "3", "--to", "5", "--json", "-o", path.string()});
  ASSERT_EQ(r.status, kExitOk) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  int rows = 0;
  while (std::getline(lines, line)) {
    EXPECT_NE(line.find("\"level\":" + std::to_string(3 + rows)), std::string::npos) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 3);
  EXPECT_GT(std::filesystem::file_size(path), 1000u);
  std::filesystem::remove(path);
  const CommandRun failing = run({"sphere", "--level", "2", "--to", "2", "-o", "/nonexistent-dir/x.ply"});
  EXPECT_EQ(failing.status, kExitFailure);
  EXPECT_NE(failing.err.find("/nonexistent-dir/x.ply"), std::string::npos) << failing.err;
}

// A file on which assimp aborts (tests/data/hostile_meshes/README.md): remesh says so on one
// line and exits 2, writing nothing, and the process running the command (this test's) is
// still here to check.
TEST(PeerCommand, RemeshOfAFileTheReaderCrashesOnExitsTwo) {
  const std::filesystem::path glb = std::filesystem::path(MEMBRANE_SOURCE_DIR) / "tests/data/hostile_meshes/corrupted-gltf1.glb";
  const auto target = std::filesystem::temp_directory_path() / ("membrane-cli-crash-" + std::to_string(::getpid()) + ".mgrid");
  const CommandRun r = run({"remesh", glb.string(), "-o", target.string(), "--level", "4", "--no-progress"});
  EXPECT_EQ(r.status, kExitUsage);
  EXPECT_EQ(r.err, glb.string() + ": cannot read: the reader crashed (signal 6, Aborted)\n");
  EXPECT_FALSE(std::filesystem::exists(target));
}

TEST(PeerCommand, SphereWritesAGridFileThatReadsBack) {
  const auto path = std::filesystem::temp_directory_path() / ("membrane-cli-test-" + std::to_string(::getpid()) + ".mgrid");
  const CommandRun r = run({"sphere", "--level", "2", "--to", "4", "-o", path.string()});
  ASSERT_EQ(r.status, kExitOk) << r.err;
  const protocol::Mgrid grid = protocol::readMgrid(path);
  EXPECT_EQ(grid.level, 4);
  EXPECT_EQ(grid.positions.size(), protocol::TetraGrid(4).gridNodeCount() * 3);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace membrane::cli
