// libFuzzer target: the scene parser and validator (protocol::parseScene) on any text. Bad
// JSON and bad scenes are std::invalid_argument (nlohmann's own errors derive from
// std::exception); anything else escaping, or a crash, is a finding. A scene that parses must
// survive toJson and parse again to the same JSON.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <string_view>

#include <nlohmann/json.hpp>

#include "membrane/protocol/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json json = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded()) return 0;
  try {
    const membrane::protocol::Scene scene = membrane::protocol::parseScene(json);
    const nlohmann::json out = membrane::protocol::toJson(scene);
    if (membrane::protocol::toJson(membrane::protocol::parseScene(out)) != out) std::abort();  // a round trip changes nothing
  } catch (const std::invalid_argument&) {
  } catch (const nlohmann::json::exception&) {
  }
  return 0;
}
