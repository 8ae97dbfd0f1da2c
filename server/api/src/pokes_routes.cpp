// /api/v1/sessions/{id}/pokes: a poke goes to every actor over its control connection, and into
// the session's events; routed_to names the actor whose tile owns the poked point's nearest node.
#include "routes.hpp"

#include "api_error.hpp"
#include "auth.hpp"
#include "membrane/planner/nearest_node.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "membrane/protocol/poke.hpp"
#include "membrane/protocol/tetra_grid.hpp"
#include "membrane/protocol/tiles.hpp"
#include "request_fields.hpp"
#include "responses.hpp"

namespace membrane::api::detail {

Reply poke(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  authorize(s, bearer(call.request));
  const json body = parseBody(call.request, false);
  protocol::Poke poke;
  try {
    poke = protocol::pokeFromJson(body, "poke");
  } catch (const protocol::json_fields::FieldError& fault) {
    failField(fault, "poke");
  }
  if (s.plan.actors.empty()) fail(409, "conflict", "session " + s.record.id + " has no actor to route the poke to");
  const protocol::TetraGrid grid(s.plan.level);
  const protocol::DistinctId node = planner::nearestNode(grid, poke.level, poke.face, poke.barycentric);
  const protocol::TileId tile = protocol::TileTree(grid).ownerAt(s.plan.tileDepth, node);
  const PeerId owner = s.plan.owners.at(state.plannerFor(s.plan.level).graph().indexOf(tile));
  const bool delivered = s.peers.at(owner).control != nullptr;
  const json pokeJson = protocol::toJson(poke);
  // Every actor: the poke's radius may reach tiles of several, and each applies the force on
  // the nodes it integrates.
  const auto message = std::make_shared<const std::string>(jsonText(json{{"type", "poke"}, {"poke", pokeJson}}));
  json deliveredTo = json::array();
  for (const PeerId actor : s.plan.actors) {
    const auto peer = s.peers.find(actor);
    if (peer == s.peers.end() || !peer->second.control) continue;
    send(peer->second.control, message);
    deliveredTo.push_back(actor);
  }
  state.publish(s, "poke", {{"poke", pokeJson}, {"routed_to", owner}, {"delivered_to", deliveredTo}});
  return jsonResponse(call.request, 202,
                      {{"routed_to", owner}, {"node", node}, {"tile", tile.code()}, {"delivered", delivered}, {"delivered_to", deliveredTo}});
}

}  // namespace membrane::api::detail
