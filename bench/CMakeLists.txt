# bench/: benchmarks that compare us with the library a user would pick instead, in one run
# (DESIGN.md), and membrane-bench, the one program that runs them (cli/). Nothing here is
# linked by the shipped programs; the peer libraries (OpenMesh, Boost.Odeint, METIS) are used
# only here and in the tests. Each folder is one benchmark, except stream/ (the machine's
# memory bandwidth, measured in the same run as the kernels it is compared with),
# reference/ (OpenMesh's butterfly, also the tests' oracle) and cli/.
find_package(nlohmann_json 3.11 REQUIRED)

add_subdirectory(stream)
add_subdirectory(reference)
add_subdirectory(subdivide)
add_subdirectory(remesh)
add_subdirectory(physics)
add_subdirectory(partition)
add_subdirectory(network)
if(MEMBRANE_WITH_RENDER)
  add_subdirectory(render)
endif()
add_subdirectory(cli)
