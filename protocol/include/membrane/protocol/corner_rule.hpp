#pragma once
// The rule butterfly subdivision uses at the tetrahedron's four valence-3 vertices
// (DESIGN.md): Zorin's valence-3 rule (smooth, the default) or the paper's duplicated edges.
// Scenes name it, peer/geometry applies it.

#include <string_view>

namespace membrane::protocol {

enum class CornerRule { Zorin, Paper };

/// "zorin" / "paper".
std::string_view toString(CornerRule rule);
/// The rule of a name; std::invalid_argument naming the value otherwise.
CornerRule parseCornerRule(std::string_view name);

}  // namespace membrane::protocol
