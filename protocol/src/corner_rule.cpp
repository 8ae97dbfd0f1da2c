#include "membrane/protocol/corner_rule.hpp"

#include <stdexcept>
#include <string>

namespace membrane::protocol {

std::string_view toString(CornerRule rule) { return rule == CornerRule::Zorin ? "zorin" : "paper"; }

CornerRule parseCornerRule(std::string_view name) {
  if (name == "zorin") return CornerRule::Zorin;
  if (name == "paper") return CornerRule::Paper;
  throw std::invalid_argument("unknown corner rule \"" + std::string(name) + "\" (one of zorin, paper)");
}

}  // namespace membrane::protocol
