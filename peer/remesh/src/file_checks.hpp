#pragma once
// Private to peer/remesh: checks of a file before assimp sees it, for formats simple enough to
// check and on which Debian's assimp 5.2.5 crashes or hangs (fuzz_mesh_file's findings). It
// reads a binary PLY cut short past its end (a segmentation fault), loops forever on a PLY
// header that never ends in "end_header", writes past its vertex array for a PLY of two vertex
// elements, allocates gigabytes for a large ASCII list count (or one it reads from a stale line),
// and reads past its arrays on OFF face lines it cannot parse. The child process contains all
// of them, but a hang costs the user the reader's whole time limit, and a crash says less than
// the fault in the file; here such a file gets its reason at once.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace membrane::remesh::detail {

/// Whether the bytes start as a PLY file does ("ply" and a line end).
bool looksLikePly(std::string_view head);

/// The first fault of a PLY file, nullopt if none is found: `head` is the file's first bytes
/// (at least the whole header, or the whole file), `fileSize` its size.
/// - The header's lines: ply; format ascii, binary_little_endian or binary_big_endian 1.0;
///   comment, obj_info; element NAME COUNT; property TYPE NAME; property list COUNT-TYPE
///   ITEM-TYPE NAME; end_header. No element or property twice in one scope.
/// - As assimp 5.2.5 reads a header: counts below 2^32; rows only in the elements whose counts
///   it reads (vertex, face, tristrips, edge, material); no property after a line that ended
///   its element's properties for assimp (a comment, obj_info or any other line).
/// - A binary body holds at least what the elements need (each list at least its count).
/// - When `head` is the whole file, the body row by row. Binary: every row within the body,
///   each list's count not negative and its values within the body too (assimp sizes a list
///   for its count before reading it: 34 GB for a uint count of 2^32 - 1). ASCII, as assimp
///   reads it: each row on a line of its own, closed by a line end, with exactly the row's
///   values, each of its type and in a form assimp's parser reads to its end, each list's
///   count within its count type and followed by that many values (assimp reserves 17.7 GB
///   for "100090000" as a char count, and reads what a short line lacks from an earlier line).
std::optional<std::string> plyFault(std::string_view head, std::uint64_t fileSize);

/// The most bytes of a file plyFault reads for its header.
inline constexpr std::size_t kMaxPlyHeaderBytes = 64 * 1024;

/// Whether the bytes start as an OFF file does: after comments (#) and white space, the
/// keyword [ST][C][N][4]OFF.
bool looksLikeOff(std::string_view head);

/// The first fault of an OFF file (the whole file in `bytes`), nullopt if none: the header
/// keyword (optional, as Geomview's format has it), then "VERTICES FACES EDGES", each vertex
/// line's numbers, and each face's corner count and indices (integers, each below the vertex
/// count). Comments (#) are skipped; a binary or 4D OFF is left to the reader.
std::optional<std::string> offFault(std::string_view bytes);

}  // namespace membrane::remesh::detail
