// libFuzzer target: protocol::decodeFrame (the renderer's frame upload, relayed to observers)
// on any bytes: an error value or a frame whose parts lie inside the bytes.
#include <cstddef>
#include <cstdint>
#include <span>

#include "membrane/protocol/frame.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)membrane::protocol::decodeFrame(std::span(reinterpret_cast<const std::byte*>(data), size));
  return 0;
}
