// libFuzzer target: a mesh file's bytes through importMesh, as membrane-peer remesh reads a file:
// assimp's reader, then everything of ours after it (the weld by position, keeping a format's
// own connectivity where the weld pinches, degenerate triangles, the closed genus-0 checks, the
// orientation). Byte 0 picks the format by the file's extension (0 .off, 1 .obj, 2 .ply, 3
// .stl); the rest is the file. The reader runs in this process (ImportLimits::contained false):
// importMesh's child process would hide a crash here, and cost a fork per input. A crash of
// assimp itself is a finding to keep from users: by checks before assimp sees the bytes, or
// by the child process, which always contains it (import_test's hostile files).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "membrane/remesh/import.hpp"

namespace {

/// One scratch directory per process (libFuzzer's -fork and -jobs run several), in memory
/// where the machine has /dev/shm.
const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    auto d = base / ("membrane-fuzz-mesh-file-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* const kExtensions[] = {".off", ".obj", ".ply", ".stl"};
  const std::filesystem::path file = scratch() / (std::string("input") + kExtensions[data[0] % 4]);
  if (std::FILE* out = std::fopen(file.c_str(), "wb")) {
    if (size > 1) std::fwrite(data + 1, 1, size - 1, out);
    std::fclose(out);
  } else {
    return 0;
  }
  membrane::remesh::ImportLimits limits;
  limits.contained = false;
  try {
    const membrane::remesh::ImportedMesh imported = membrane::remesh::importMesh(file, limits);
    // What importMesh returns passes its own checks.
    if (membrane::remesh::closedGenusZeroFault(imported.mesh)) __builtin_trap();
  } catch (const membrane::remesh::MeshError&) {
    // A file that is no closed genus-0 mesh: the answer for most inputs.
  }
  std::filesystem::remove(file);
  return 0;
}
