#pragma once
// Private to peer/remesh: a PLY file's header, read before assimp sees the file. Debian's
// assimp 5.2.5 reads a binary PLY cut short past its end (a segmentation fault), and loops
// forever on a header that never ends in "end_header"; the child process contains both, but a
// hang costs the user the reader's whole time limit. What the PLY format allows is simple
// enough to check here (the header's grammar, and that a binary body is long enough for the
// elements it declares), so such a file gets its reason at once.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace membrane::remesh::detail {

/// Whether the bytes start as a PLY file does ("ply" and a line end).
bool looksLikePly(std::string_view head);

/// The first fault of a PLY file, nullopt if none is found: `head` is the file's first bytes
/// (at least the whole header, or the whole file), `fileSize` its size. Checks the header's
/// lines (ply; format ascii, binary_little_endian or binary_big_endian 1.0; comment, obj_info;
/// element NAME COUNT; property TYPE NAME; property list COUNT-TYPE ITEM-TYPE NAME;
/// end_header), and for a binary body that it holds at least what the elements need (each list
/// at least its count). An ASCII body is left to the reader.
std::optional<std::string> plyFault(std::string_view head, std::uint64_t fileSize);

/// The most bytes of a file plyFault reads for its header.
inline constexpr std::size_t kMaxPlyHeaderBytes = 64 * 1024;

}  // namespace membrane::remesh::detail
