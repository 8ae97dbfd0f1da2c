#include "membrane/api/request_target.hpp"

namespace membrane::api {

namespace {

int hexDigit(char ch) {
  if (ch >= '0' && ch <= '9') return ch - '0';
  if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
  if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
  return -1;
}

std::optional<std::string> decode(std::string_view text, bool plusIsSpace) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    char ch = text[i];
    if (ch == '%') {
      if (i + 2 >= text.size()) return std::nullopt;
      const int hi = hexDigit(text[i + 1]);
      const int lo = hexDigit(text[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      ch = char(hi * 16 + lo);
      i += 2;
    } else if (plusIsSpace && ch == '+') {
      ch = ' ';
    }
    if (ch == '\0') return std::nullopt;
    out.push_back(ch);
  }
  return out;
}

}  // namespace

std::optional<RequestTarget> parseTarget(std::string_view target) {
  if (target.empty() || target.front() != '/') return std::nullopt;
  RequestTarget result;
  const auto question = target.find('?');
  const std::string_view path = target.substr(0, question);
  if (question != std::string_view::npos) {
    std::string_view query = target.substr(question + 1);
    while (!query.empty()) {
      const auto amp = query.find('&');
      const std::string_view pair = query.substr(0, amp);
      query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
      if (pair.empty()) continue;
      const auto eq = pair.find('=');
      auto key = decode(pair.substr(0, eq), true);
      auto value = decode(eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1), true);
      if (!key || !value) return std::nullopt;
      result.query.emplace(std::move(*key), std::move(*value));
    }
  }
  auto decodedPath = decode(path, false);
  if (!decodedPath) return std::nullopt;
  result.path = *decodedPath;
  // Split the raw path so that an escaped '/' stays inside its segment.
  std::string_view rest = path.substr(1);
  while (!rest.empty()) {
    const auto slash = rest.find('/');
    auto segment = decode(rest.substr(0, slash), false);
    if (!segment) return std::nullopt;
    const bool last = slash == std::string_view::npos;
    if (segment->empty() && !last) return std::nullopt;  // "//"
    if (*segment == "." || *segment == "..") return std::nullopt;
    if (!segment->empty()) result.segments.push_back(std::move(*segment));
    rest = last ? std::string_view() : rest.substr(slash + 1);
  }
  return result;
}

}  // namespace membrane::api
