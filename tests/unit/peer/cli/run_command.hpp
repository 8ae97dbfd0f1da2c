#pragma once
// membrane-peer's command line run in-process, as the CLI tests call it.
#include <sstream>
#include <string>
#include <vector>

#include "membrane/cli/commands.hpp"

namespace membrane::cli {

struct CommandRun {
  int status;
  std::string out, err;
};

inline CommandRun run(std::vector<std::string> args) {
  args.insert(args.begin(), "membrane-peer");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  std::ostringstream out, err;
  const int status = runPeerCommand(int(argv.size()), argv.data(), out, err);
  return {status, out.str(), err.str()};
}

}  // namespace membrane::cli
