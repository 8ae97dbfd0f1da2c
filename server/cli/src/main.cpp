#include <iostream>

#include "membrane/coordinator_cli/coordinator_command.hpp"

int main(int argc, char** argv) { return membrane::coordinator_cli::runCoordinatorCommand(argc, argv, std::cout, std::cerr); }
