#pragma once
// Secrets of the API: owner and peer tokens (bearer tokens), the session key peers authenticate
// packets with, and the hashes the store keeps instead of tokens. libsodium underneath.

#include <string>
#include <string_view>

namespace membrane::api {

/// 32 random bytes from the system's generator, as 64 lowercase hex characters.
std::string randomHex32();
/// BLAKE2b-256 of a token, hex: what the store keeps, so that the file gives away no token.
std::string tokenHash(std::string_view token);
/// Constant-time comparison of two equal-length strings (false when the lengths differ).
bool sameSecret(std::string_view a, std::string_view b);
/// 8 random bytes as 16 hex characters: session ids.
std::string randomHex8();

}  // namespace membrane::api
