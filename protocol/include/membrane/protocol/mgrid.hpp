#pragma once
// The .mgrid geometry file: the 3D position of every node of a TetraGrid, written by the
// geometry pipeline (DESIGN.md, "Geometry pipeline") and read by peers that build a scene.
//
// Layout, version 1. Every integer is unsigned little-endian, every value an IEEE-754 binary64
// little-endian; bytes are written one by one, never as a struct dump.
//
//   offset  size  field
//        0     8  magic 89 4D 47 52 0D 0A 1A 0A  ("\x89MGR\r\n\x1a\n", PNG's scheme)
//        8     4  version     = 1
//       12     4  level       1..11, N = 2^level
//       16     4  rows        = N + 1
//       20     4  cols        = 2N + 1
//       24     4  components  = 3 (x, y, z)
//       28     4  reserved    = 0
//       32  24RC  positions: rows * cols nodes, row-major (node (r, c) at r * cols + c),
//                 x, y, z of each; the seam duplicates of TetraGrid are stored too and must
//                 equal their canonical node bit for bit (as doubles: -0 == +0)
//   32+24RC    4  CRC-32 (zlib's, polynomial 0xEDB88320) of every byte before it
//
// The magic catches the usual mangling: 0x89 does not survive a 7-bit channel, CR LF is
// changed by CRLF <-> LF conversion, 0x1A stops a DOS `type`, the final LF is changed by
// LF -> CRLF conversion; none of it is a valid start of a text file in UTF-8.
//
// Decoding treats every byte as hostile: decodeMgrid validates sizes before it reads anything
// past them and never throws; it reports the first fault it finds.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace membrane::protocol {

inline constexpr std::array<std::byte, 8> kMgridMagic = {
    std::byte{0x89}, std::byte{'M'},  std::byte{'G'},  std::byte{'R'},
    std::byte{'\r'}, std::byte{'\n'}, std::byte{0x1A}, std::byte{'\n'}};
inline constexpr std::uint32_t kMgridVersion = 1;
inline constexpr std::uint32_t kMgridComponents = 3;
inline constexpr std::size_t kMgridHeaderBytes = 32;
inline constexpr std::size_t kMgridChecksumBytes = 4;

/// Positions of every grid node of TetraGrid(level): 3 * rows * cols doubles, row-major,
/// x, y, z per node, seam duplicates included.
struct Mgrid {
  int level = 0;
  std::vector<double> positions;
  friend bool operator==(const Mgrid&, const Mgrid&) = default;
};

/// Exact size in bytes of the .mgrid file of a level; std::invalid_argument outside 1..11.
std::size_t mgridFileSize(int level);

/// The file's bytes. std::invalid_argument when the level is out of range, the number of
/// values does not match the level, a value is not finite, or a seam duplicate differs from
/// its canonical node (a file the decoder would reject).
std::vector<std::byte> encodeMgrid(const Mgrid& grid);

/// Either the grid or why the bytes are not a valid .mgrid file.
struct MgridDecodeResult {
  std::optional<Mgrid> grid;
  std::string error;  // empty when grid holds a value
  explicit operator bool() const { return grid.has_value(); }
};

/// Never throws: any fault of the bytes (and a failed allocation) comes back as an error.
MgridDecodeResult decodeMgrid(std::span<const std::byte> bytes) noexcept;

/// Writes to a temporary file beside path, then renames it over path, so that a failure leaves
/// no partial file. std::invalid_argument as encodeMgrid; std::runtime_error naming the path
/// when the file cannot be written.
void writeMgrid(const std::filesystem::path& path, const Mgrid& grid);

/// std::runtime_error "<path>: <what is wrong>" when the file cannot be read or is not valid.
Mgrid readMgrid(const std::filesystem::path& path);

}  // namespace membrane::protocol
