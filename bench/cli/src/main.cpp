#include <iostream>

#include "membrane/bench_cli/bench_command.hpp"

int main(int argc, char** argv) { return membrane::bench_cli::runBenchCommand(argc, argv, std::cout, std::cerr); }
