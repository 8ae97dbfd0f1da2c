#pragma once
// bench/cli: membrane-bench, the program that runs every benchmark of bench/ as a subcommand
// of the same name (subdivide, remesh, work-precision, stability, physics, partition). Each
// prints JSON lines on standard output and its progress on standard error; the figures it
// compares come from one run (ours and the peer library's, and the memory bandwidth).

#include <iosfwd>

namespace membrane::bench_cli {

/// membrane-bench's whole command line; returns the exit status (membrane/cli/exit_status.hpp).
int runBenchCommand(int argc, char** argv, std::ostream& out, std::ostream& err);

}  // namespace membrane::bench_cli
