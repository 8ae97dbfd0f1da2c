#include "auth.hpp"

#include <boost/beast/http/field.hpp>

#include "api_error.hpp"
#include "membrane/api/tokens.hpp"

namespace membrane::api::detail {

std::optional<std::string> bearer(const Request& request) {
  const auto header = request[boost::beast::http::field::authorization];
  constexpr std::string_view kScheme = "Bearer ";
  if (header.size() > kScheme.size() && header.substr(0, kScheme.size()) == kScheme) {
    return std::string(header.substr(kScheme.size()));
  }
  return std::nullopt;
}

Caller authorize(const SessionState& s, const std::optional<std::string>& token) {
  if (!token || token->empty()) {
    fail(401, "unauthorized", "this call needs the session owner's or a peer's token (Authorization: Bearer ...)");
  }
  const std::string hash = tokenHash(*token);
  if (sameSecret(hash, s.record.ownerTokenHash)) return {true, 0};
  for (const auto& [id, p] : s.peers) {
    if (sameSecret(hash, p.record.tokenHash)) return {false, id};
  }
  fail(403, "forbidden", "the token is not valid for session " + s.record.id);
}

void requireViewer(const SessionState& s, const std::optional<std::string>& token) {
  if (!s.record.viewerTokenHash) return;
  if (!token || token->empty()) {
    fail(401, "unauthorized", "session " + s.record.id +
                                  " is private: reading it needs its viewer token, the owner's or a peer's "
                                  "(Authorization: Bearer ..., or ?token= on a WebSocket)");
  }
  if (sameSecret(tokenHash(*token), *s.record.viewerTokenHash)) return;
  authorize(s, token);  // the owner or a peer; 403 for anything else
}

void requireOwner(const Caller& caller, std::string_view what) {
  if (!caller.owner) fail(403, "forbidden", std::string(what) + " needs the session owner's token");
}

std::optional<std::string> socketToken(const Request& request, const RequestTarget& target) {
  if (std::optional<std::string> token = bearer(request)) return token;
  if (const auto t = target.query.find("token"); t != target.query.end()) return t->second;
  return std::nullopt;
}

void requirePeersOwnToken(const SessionState& s, PeerId peer, const std::optional<std::string>& token, std::string_view what) {
  if (authorize(s, token).peer != peer) fail(403, "forbidden", "a " + std::string(what) + " needs the peer's own token");
}

}  // namespace membrane::api::detail
