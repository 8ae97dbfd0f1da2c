#pragma once
// A command line made of subcommands (CLI11), each registered by a function of its own that
// binds its options and says what runs once they are parsed; the one parse and dispatch of
// membrane-peer and membrane-bench: usage errors, --help, exit statuses, exceptions to
// one-line messages.

#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "membrane/cli/exit_status.hpp"

namespace membrane::cli {

/// A subcommand of the app and what runs it: its options live in the closure, bound to the
/// subcommand when it was added.
struct Subcommand {
  CLI::App* command = nullptr;
  std::function<int(std::ostream& out, std::ostream& err)> run;
};

/// Parses argv with `app` (which requires one subcommand) and runs the one given. Usage
/// errors print CLI11's message and return kExitUsage (--help: the help, kExitOk). What the
/// run throws becomes one line "<app name>: <what>" on err: invalid_argument (bad input)
/// returns kExitUsage, any other exception kExitFailure.
int runSubcommands(CLI::App& app, const std::vector<Subcommand>& subcommands, int argc, char** argv, std::ostream& out,
                   std::ostream& err);

}  // namespace membrane::cli
