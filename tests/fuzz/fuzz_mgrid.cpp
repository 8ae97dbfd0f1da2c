// libFuzzer target: protocol::decodeMgrid on any bytes. It is noexcept and returns an error
// value; a valid grid must encode back to the same bytes.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>

#include "membrane/protocol/mgrid.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto bytes = std::span(reinterpret_cast<const std::byte*>(data), size);
  const membrane::protocol::MgridDecodeResult result = membrane::protocol::decodeMgrid(bytes);
  if (result.grid) {
    const auto again = membrane::protocol::encodeMgrid(*result.grid);
    if (again.size() != size || std::memcmp(again.data(), data, size) != 0) std::abort();  // a decoded file re-encodes to itself
  }
  return 0;
}
