# protocol/: the shared vocabulary (grid addressing, tiles, .mgrid, Poke, scenes, the UDP packet
# codec). No I/O but files.
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
# The UDP packet codec (src/packet.cpp): ChaCha20-Poly1305 and zstd, neither in a public header.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)

membrane_library(protocol
  SOURCES
    src/tetra_grid.cpp
    src/tiles.cpp
    src/corner_rule.cpp
    src/mgrid.cpp
    src/poke.cpp
    src/scene.cpp
    src/partition.cpp
    src/endpoint.cpp
    src/packet.cpp
    src/frame.cpp
  PUBLIC_DEPS nlohmann_json::nlohmann_json
  PRIVATE_DEPS ZLIB::ZLIB PkgConfig::SODIUM PkgConfig::ZSTD)
# One translation unit (CMake's unity build): nlohmann-json compiles once, not once a file.
set_target_properties(membrane_protocol PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
