#pragma once
// Private to peer/control: pieces both the REST client and the control channel use.

#include <string>
#include <string_view>

namespace membrane::control::detail {

/// A path segment percent-encoded (anything but RFC 3986's unreserved characters), so a session
/// id a user typed can never change the request target's shape.
std::string pathSegment(std::string_view text);
/// Whether text is a token of the API: 64 lowercase hex characters (safe in a header).
bool isToken(std::string_view text);
/// "Connection refused" -> "connection refused", for messages that go after a colon.
std::string lowerFirst(std::string text);

}  // namespace membrane::control::detail
