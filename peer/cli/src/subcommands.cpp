#include "membrane/cli/subcommands.hpp"

#include <ostream>
#include <sstream>
#include <stdexcept>

namespace membrane::cli {

int runSubcommands(CLI::App& app, const std::vector<Subcommand>& subcommands, int argc, char** argv, std::ostream& out,
                   std::ostream& err) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    std::ostringstream o, x;
    const int status = app.exit(e, o, x);
    out << o.str();
    err << x.str();
    return status == 0 ? kExitOk : kExitUsage;
  }
  for (const Subcommand& subcommand : subcommands) {
    if (!subcommand.command->parsed()) continue;
    try {
      return subcommand.run(out, err);
    } catch (const std::invalid_argument& e) {
      err << app.get_name() << ": " << e.what() << "\n";
      return kExitUsage;
    } catch (const std::exception& e) {
      err << app.get_name() << ": " << e.what() << "\n";
      return kExitFailure;
    }
  }
  return kExitUsage;  // unreachable while app requires a subcommand
}

}  // namespace membrane::cli
