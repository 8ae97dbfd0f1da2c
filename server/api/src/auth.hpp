#pragma once
// Private to server/api: who is calling. A session's owner and each of its peers hold a bearer
// token (tokens.hpp), and so do the observers of a private session (its viewer token); the
// state keeps only their hashes.

#include <optional>
#include <string>
#include <string_view>

#include "membrane/api/coordinator.hpp"
#include "membrane/api/request_target.hpp"
#include "state.hpp"

namespace membrane::api::detail {

/// The session's owner or one of its peers.
struct Caller {
  bool owner = false;
  PeerId peer = 0;
};

/// The token of "Authorization: Bearer ...", if any.
std::optional<std::string> bearer(const Request& request);
/// A WebSocket upgrade's token: Authorization: Bearer, or ?token= for a client that cannot set
/// headers (a browser).
std::optional<std::string> socketToken(const Request& request, const RequestTarget& target);
/// 403 unless the token is the peer's own (a peer's control and frame upload connections);
/// `what` names the connection in the message.
void requirePeersOwnToken(const SessionState& s, PeerId peer, const std::optional<std::string>& token, std::string_view what);
/// The caller behind a token: 401 without one, 403 with one that is neither the owner's nor a peer's.
Caller authorize(const SessionState& s, const std::optional<std::string>& token);
/// Reading a private session (one created with "private": true: its state, geometry, partition,
/// events and frames) needs its viewer token, the owner's or one of its peers': 401 without a
/// token, 403 with another. Anybody may read a session that is not private.
void requireViewer(const SessionState& s, const std::optional<std::string>& token);
/// 403 unless the caller is the owner; `what` names the action in the message.
void requireOwner(const Caller& caller, std::string_view what);

}  // namespace membrane::api::detail
