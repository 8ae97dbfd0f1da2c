#pragma once
// A command line (membrane-peer's, membrane-bench's) run in-process, as the CLI tests call it:
// the same function main() calls, with the program's name as argv[0].
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

namespace membrane::test_support {

struct CommandRun {
  int status;
  std::string out, err;
};

/// command: int(int argc, char** argv, std::ostream& out, std::ostream& err).
template <class Command>
CommandRun runCommand(Command command, std::string program, std::vector<std::string> args) {
  args.insert(args.begin(), std::move(program));
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  std::ostringstream out, err;
  const int status = command(int(argv.size()), argv.data(), out, err);
  return {status, out.str(), err.str()};
}

}  // namespace membrane::test_support
