#pragma once
// membrane-peer's command line run in-process, as the CLI tests call it.
#include <string>
#include <vector>

#include "command_run.hpp"
#include "membrane/cli/commands.hpp"

namespace membrane::cli {

using test_support::CommandRun;

inline CommandRun run(std::vector<std::string> args) {
  return test_support::runCommand(runPeerCommand, "membrane-peer", std::move(args));
}

}  // namespace membrane::cli
