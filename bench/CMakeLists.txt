# bench/: benchmarks that compare us with the library a user would pick instead, in one run
# (DESIGN.md). reference/ wraps the peer libraries; each other folder is one benchmark.
find_package(OpenMesh REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)

add_subdirectory(reference)
add_subdirectory(subdivide)
add_subdirectory(remesh)
add_subdirectory(physics)
add_subdirectory(partition)
