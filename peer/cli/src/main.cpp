#include <iostream>

#include "membrane/cli/commands.hpp"

int main(int argc, char** argv) { return membrane::cli::runPeerCommand(argc, argv, std::cout, std::cerr); }
