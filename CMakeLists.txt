cmake_minimum_required(VERSION 3.25)
project(membrane VERSION 0.1.0 DESCRIPTION "Real-time deformable closed surfaces, shared by several people"
        LANGUAGES CXX)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(MembraneOptions)

# The parts of DESIGN.md. protocol/ depends on nothing of ours; peer/ and server/ on protocol/;
# bench/ (membrane-bench) on whatever it measures. The shipped programs link nothing of bench/.
add_subdirectory(protocol)
add_subdirectory(peer)
add_subdirectory(server)
# What a deployment needs beside the two programs (docker/'s run image is such a prefix): the
# observer page the coordinator serves (--webui) and the bundled scenes.
include(GNUInstallDirs)
install(DIRECTORY webui/ DESTINATION ${CMAKE_INSTALL_DATADIR}/membrane/webui PATTERN README.md EXCLUDE)
install(DIRECTORY scenes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/membrane/scenes)

if(MEMBRANE_WITH_BENCH)
  add_subdirectory(bench)
endif()

if(MEMBRANE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MEMBRANE_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
