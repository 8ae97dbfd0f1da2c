#pragma once
// server/cli: the membrane-coordinator command. main.cpp only calls this, so the tests run
// the same code users do.
//
//   membrane-coordinator --listen 127.0.0.1:8080 --data DIR [--webui DIR] [--threads N]

#include <iosfwd>

namespace membrane::coordinator_cli {

/// Exit status: 0 after a graceful stop, 1 when the server could not start, 2 for bad arguments.
int runCoordinatorCommand(int argc, char** argv, std::ostream& out, std::ostream& err);

}  // namespace membrane::coordinator_cli
