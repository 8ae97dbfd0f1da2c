// membrane-bench's command line, called in-process: every benchmark is a subcommand, bad usage
// exits 2 with a message, and a small run prints its JSON lines.
#include "membrane/bench_cli/bench_command.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "command_run.hpp"
#include "membrane/cli/exit_status.hpp"

namespace membrane::bench_cli {
namespace {

using BenchRun = test_support::CommandRun;

BenchRun run(std::vector<std::string> args) {
  return test_support::runCommand(runBenchCommand, "membrane-bench", std::move(args));
}

TEST(BenchCommand, HelpListsEveryBenchmark) {
  const BenchRun r = run({"--help"});
  EXPECT_EQ(r.status, cli::kExitOk);
  for (const char* name : {"subdivide", "remesh", "work-precision", "stability", "physics", "partition"}) {
    EXPECT_NE(r.out.find(name), std::string::npos) << name << " missing from\n" << r.out;
    const BenchRun help = run({name, "--help"});
    EXPECT_EQ(help.status, cli::kExitOk) << name;
    EXPECT_NE(help.out.find("--json"), std::string::npos) << name << ":\n" << help.out;
  }
}

TEST(BenchCommand, BadUsageExitsTwoWithAMessage) {
  for (const auto& args : std::vector<std::vector<std::string>>{{},
                                                                 {"nonsense"},
                                                                 {"subdivide", "--levels", "11"},
                                                                 {"subdivide", "--repetitions", "2"},
                                                                 {"remesh", "--levels", "0"},
                                                                 {"physics", "--levels", "12"},
                                                                 {"physics", "--scene", "/no/such/scene.json"},
                                                                 {"partition", "--actors", "0"},
                                                                 {"stability", "--bogus"}}) {
    const BenchRun r = run(args);
    EXPECT_EQ(r.status, cli::kExitUsage) << ::testing::PrintToString(args);
    EXPECT_FALSE(r.err.empty()) << "no message for " << ::testing::PrintToString(args);
    EXPECT_TRUE(r.out.empty()) << ::testing::PrintToString(args);
  }
}

TEST(BenchCommand, AnOptionTheBenchRefusesIsOneLineAndExitTwo) {
  // Levels 4 .. 11 pass the command line; the bench itself refuses an actor count above the
  // level's tile count (invalid_argument), which comes back as usage.
  const BenchRun r = run({"partition", "--levels", "4", "--actors", "64"});
  EXPECT_EQ(r.status, cli::kExitUsage) << r.out << r.err;
  EXPECT_EQ(r.err.rfind("membrane-bench: ", 0), 0u) << r.err;
}

TEST(BenchCommand, SubdividePrintsOneJsonLinePerLevelAndCorner) {
  const BenchRun r = run({"subdivide", "--json", "--levels", "2,3", "--repetitions", "5"});
  ASSERT_EQ(r.status, cli::kExitOk) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  int count = 0;
  while (std::getline(lines, line)) {
    const auto d = nlohmann::json::parse(line);
    EXPECT_EQ(d["bench"], "subdivide");
    EXPECT_EQ(d["level_to"].get<int>(), d["level_from"].get<int>() + 1);
    ++count;
  }
  EXPECT_EQ(count, 2 * 2);  // two levels, two corner rules
}

}  // namespace
}  // namespace membrane::bench_cli
