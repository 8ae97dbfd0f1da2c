#include "file_checks.hpp"

#include <algorithm>
#include <charconv>
#include <system_error>
#include <utility>
#include <vector>

namespace membrane::remesh::detail {

namespace {

/// The whole token as a T, in range (from_chars alone leaves an out-of-range value as it was:
/// an element count of a hundred digits read as 0, which assimp read as 3 billion).
template <class T>
bool parse(std::string_view token, T& value) {
  const auto end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return ec == std::errc() && ptr == end;
}

/// Bytes of a PLY scalar type; 0 for a name that is none.
std::uint64_t scalarBytes(std::string_view type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "int32" || type == "uint32" || type == "float" || type == "float32") return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

bool isIntegerType(std::string_view type) { return scalarBytes(type) != 0 && type != "float" && type != "float32" && type != "double" && type != "float64"; }

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t at = 0;
  while (at < line.size()) {
    while (at < line.size() && (line[at] == ' ' || line[at] == '\t')) ++at;
    const std::size_t start = at;
    while (at < line.size() && line[at] != ' ' && line[at] != '\t') ++at;
    if (at > start) out.push_back(line.substr(start, at - start));
  }
  return out;
}

struct Property {
  std::string name;
  std::string type;       // a scalar's, or a list's items'
  std::string countType;  // a list's count; empty for a scalar
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::uint64_t minimumRowBytes = 0;  // fixed properties, plus each list's count
  std::vector<Property> properties;
};

/// The range of a PLY integer type.
std::pair<std::int64_t, std::int64_t> integerRange(std::string_view type) {
  if (type == "char" || type == "int8") return {-128, 127};
  if (type == "uchar" || type == "uint8") return {0, 255};
  if (type == "short" || type == "int16") return {-32768, 32767};
  if (type == "ushort" || type == "uint16") return {0, 65535};
  if (type == "int" || type == "int32") return {-2147483648LL, 2147483647LL};
  return {0, 4294967295LL};  // uint, uint32
}

/// An ASCII body's lines, as assimp's reader takes them: it reads one line per row of an
/// element and parses the row's values from that line alone.
class AsciiLines {
 public:
  AsciiLines(std::string_view text, std::size_t firstLineNumber) : text_(text), number_(firstLineNumber - 1) {}
  /// The next line without its line end (LF or CR LF), nullopt past the text's end; `ended`
  /// says whether a line end closes it.
  std::optional<std::string_view> next(bool& ended) {
    if (at_ >= text_.size()) return std::nullopt;
    const std::size_t end = std::min(text_.find('\n', at_), text_.size());
    std::string_view line = text_.substr(at_, end - at_);
    ended = end < text_.size();
    if (ended && line.ends_with('\r')) line.remove_suffix(1);
    at_ = end + 1;
    ++number_;
    return line;
  }
  std::size_t number() const { return number_; }

 private:
  std::string_view text_;
  std::size_t at_ = 0, number_;
};

/// A token as a message quotes it: at most 40 bytes, each byte outside printable ASCII as \xNN.
std::string quoted(std::string_view token) {
  static const char* const kHex = "0123456789abcdef";
  std::string out = "\"";
  for (const char c : token.substr(0, 40)) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= 0x20 && byte < 0x7f && c != '"' && c != '\\') {
      out += c;
    } else {
      out += "\\x";
      out += kHex[byte >> 4];
      out += kHex[byte & 15];
    }
  }
  return out + (token.size() > 40 ? "...\"" : "\"");
}

bool allDigits(std::string_view text) {
  return std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool equalsIgnoringCase(std::string_view text, std::string_view lower) {
  return text.size() == lower.size() && std::equal(text.begin(), text.end(), lower.begin(), [](char a, char b) { return (a | 0x20) == b; });
}

/// Why a token is no value of a PLY type, nullopt if it is one. A value must be one assimp's
/// parser reads to its end, or the next value would start inside it: its strtoul10 takes no
/// sign, and its fast_atoreal_move stops at "nan(...)"'s parenthesis and leaves its place
/// where the digits before the point overflow 64 bits, so that the next property reads the
/// same digits again (a list's count of 4.4e39, wrapped to 477 million values).
std::optional<std::string> valueFault(std::string_view token, std::string_view type) {
  if (isIntegerType(type)) {
    const bool isSigned = integerRange(type).first < 0;
    std::string_view digits = token;
    if (isSigned && digits.size() > 1 && (digits[0] == '+' || digits[0] == '-')) digits.remove_prefix(1);
    if (digits.empty() || !allDigits(digits)) return isSigned ? "is not an integer" : "is not an unsigned integer (digits only)";
    std::int64_t value = 0;
    if (!parse(token.starts_with('+') ? token.substr(1) : token, value)) return "is not an integer in range";
    const auto [low, high] = integerRange(type);
    if (value < low || value > high) return "is out of range for " + std::string(type);
    return std::nullopt;
  }
  std::string_view rest = token;
  if (!rest.empty() && (rest[0] == '+' || rest[0] == '-')) rest.remove_prefix(1);
  if (equalsIgnoringCase(rest, "nan") || equalsIgnoringCase(rest, "inf") || equalsIgnoringCase(rest, "infinity")) {
    return std::nullopt;
  }
  // DIGITS [. DIGITS] [e [+-] DIGITS], a digit on one side of the point at least.
  const std::size_t point = std::min(rest.find_first_of(".eE"), rest.size());
  const std::string_view whole = rest.substr(0, point);
  rest.remove_prefix(point);
  std::string_view fraction;
  if (rest.starts_with('.')) {
    fraction = rest.substr(1, std::min(rest.find_first_of("eE"), rest.size()) - 1);
    rest.remove_prefix(1 + fraction.size());
  }
  std::string_view exponent;
  if (!rest.empty() && (rest[0] == 'e' || rest[0] == 'E')) {
    exponent = rest.substr(1);
    if (!exponent.empty() && (exponent[0] == '+' || exponent[0] == '-')) exponent.remove_prefix(1);
    rest = {};
    if (exponent.empty()) return "is not a number (no digits after its exponent's e)";
  }
  if (!rest.empty() || !allDigits(whole) || !allDigits(fraction) || !allDigits(exponent) || (whole.empty() && fraction.empty())) {
    return "is not a number";
  }
  if (whole.size() > 19) return "has more than 19 digits before its point";
  if (exponent.size() > 4) return "has more than 4 digits in its exponent";
  double value = 0;
  if (!parse(token.starts_with('+') ? token.substr(1) : token, value)) return "is not a number in range";
  return std::nullopt;
}

/// The first byte of an ASCII body assimp's line reader would take otherwise than this check:
/// a NUL, a form feed or a CR alone ends a line for it, and a CR it meets at a line's start
/// makes it skip to the next LF.
std::optional<std::string> asciiBodyByteFault(std::string_view body, std::size_t firstLineNumber) {
  std::size_t line = firstLineNumber;
  for (std::size_t i = 0; i < body.size(); ++i) {
    const char c = body[i];
    const auto byte = static_cast<unsigned char>(c);
    if (c == '\n') {
      ++line;
    } else if (c == '\r') {
      if (i + 1 == body.size() || body[i + 1] != '\n') return "ASCII PLY, line " + std::to_string(line) + ": a carriage return not followed by a line feed";
    } else if ((byte < 0x20 && c != '\t') || byte >= 0x7f) {
      return "ASCII PLY, line " + std::to_string(line) + ": " + (byte > 0x7f ? "a byte past ASCII (" : "a control character (") +
             quoted(std::string_view(&c, 1)) + ")";
    }
  }
  return std::nullopt;
}

/// The first fault of an ASCII PLY body: each element's rows in order, each on a line of its
/// own that a line end closes, and on it exactly its properties' values: each scalar a value of
/// its type, each list a count of its count type followed by that many values. assimp 5.2.5
/// reads a row from its line alone and reuses one buffer for every line; where a row's line
/// holds fewer values than its properties, it reads the rest from what an earlier, longer line
/// left in the buffer after this one's end.
std::optional<std::string> asciiBodyFault(std::string_view body, std::size_t firstLineNumber, const std::vector<Element>& elements) {
  if (auto fault = asciiBodyByteFault(body, firstLineNumber)) return fault;
  AsciiLines lines(body, firstLineNumber);
  for (const Element& e : elements) {
    for (std::uint64_t row = 0; row < e.count; ++row) {
      const std::string rowName = "element " + e.name + " " + std::to_string(row) + " of " + std::to_string(e.count);
      bool ended = false;
      const std::optional<std::string_view> line = lines.next(ended);
      if (!line) return "ASCII PLY: the file ends before " + rowName;
      const std::string where = "ASCII PLY, line " + std::to_string(lines.number()) + " (" + rowName + ")";
      const std::vector<std::string_view> values = words(*line);
      if (values.empty()) return where + ": an empty line (each row is one line)";
      std::size_t next = 0;
      for (const Property& p : e.properties) {
        std::uint64_t items = 1;
        if (!p.countType.empty()) {
          if (next == values.size()) return where + ", property " + p.name + ": the line ends before its count";
          const std::string_view count = values[next++];
          if (auto fault = valueFault(count, p.countType)) return where + ", property " + p.name + ": the count " + quoted(count) + " " + *fault;
          if (count.starts_with('-')) return where + ", property " + p.name + ": a negative count";
          parse(count.starts_with('+') ? count.substr(1) : count, items);  // in range: valueFault said so
        }
        // A list can hold no more values than its line has left.
        if (items > values.size() - next) return where + ", property " + p.name + ": the line ends in it";
        for (std::uint64_t i = 0; i < items; ++i) {
          const std::string_view value = values[next++];
          if (auto fault = valueFault(value, p.type)) return where + ", property " + p.name + ": " + quoted(value) + " " + *fault;
        }
      }
      if (next < values.size()) {
        return where + ": " + std::to_string(values.size() - next) + " value(s) past its properties, from " + quoted(values[next]);
      }
      if (!ended) return where + ": the file ends without a line end after its values";
    }
  }
  return std::nullopt;
}

/// The first fault of a binary PLY body: each row's values within the body, each list's count
/// not negative and its values within the body too. assimp 5.2.5 sizes a list for its count
/// before it reads a value of it: 34 GB for a uint count of 2^32 - 1, or a char count of -1
/// (which it takes as 2^32 - 1).
std::optional<std::string> binaryBodyFault(std::string_view body, const std::vector<Element>& elements, bool bigEndian) {
  std::uint64_t at = 0;
  const std::uint64_t size = body.size();
  for (const Element& e : elements) {
    for (std::uint64_t row = 0; row < e.count; ++row) {
      for (const Property& p : e.properties) {
        const auto where = [&] {
          return "binary PLY: element " + e.name + " " + std::to_string(row) + " of " + std::to_string(e.count) + ", property " + p.name;
        };
        std::uint64_t items = 1;
        if (!p.countType.empty()) {
          const std::uint64_t bytes = scalarBytes(p.countType);
          if (bytes > size - at) return where() + ": the file ends in its count";
          std::uint64_t raw = 0;
          for (std::uint64_t i = 0; i < bytes; ++i) {
            const auto byte = static_cast<unsigned char>(body[at + (bigEndian ? i : bytes - 1 - i)]);
            raw = raw << 8 | byte;
          }
          at += bytes;
          const bool negative = integerRange(p.countType).first < 0 && (raw >> (8 * bytes - 1)) != 0;
          if (negative) return where() + ": a negative count";
          items = raw;
        }
        const std::uint64_t itemBytes = scalarBytes(p.type);
        if (items > (size - at) / itemBytes) {
          return where() + ": " + (p.countType.empty() ? "the file ends in it" : "its count " + std::to_string(items) + " asks for " +
                                   std::to_string(items) + " x " + std::to_string(itemBytes) + " bytes, and " + std::to_string(size - at) + " are left");
        }
        at += items * itemBytes;
      }
    }
  }
  return std::nullopt;
}

}  // namespace

bool looksLikePly(std::string_view head) { return head.starts_with("ply\n") || head.starts_with("ply\r\n"); }

std::optional<std::string> plyFault(std::string_view head, std::uint64_t fileSize) {
  if (!looksLikePly(head)) return "not a PLY file (it does not start with the line \"ply\")";
  std::size_t at = 0, lineNumber = 0;
  bool binary = false, bigEndian = false, haveFormat = false;
  std::vector<Element> elements;
  std::size_t propertiesEnd = 0;  // the line that ended the last element's properties; 0: none yet
  for (;;) {
    const std::size_t end = head.find('\n', at);
    if (end == std::string_view::npos || end >= kMaxPlyHeaderBytes) {
      return "PLY header: no \"end_header\" line in the first " + std::to_string(std::min(head.size(), kMaxPlyHeaderBytes)) + " bytes";
    }
    std::string_view line = head.substr(at, end - at);
    if (line.ends_with('\r')) line.remove_suffix(1);
    at = end + 1;
    ++lineNumber;
    const std::string where = "PLY header, line " + std::to_string(lineNumber) + ": ";
    // Text, as assimp reads it: it ends a line at a NUL or a form feed too, and so reads another
    // header than this check would (a NUL inside a property's name made it reserve 17.7 GB). Bytes
    // past ASCII only in comments (a name in UTF-8).
    const bool comment = line.starts_with("comment") || line.starts_with("obj_info");
    for (const char c : line) {
      const auto byte = static_cast<unsigned char>(c);
      if ((byte < 0x20 && c != '\t') || byte == 0x7f || (byte > 0x7f && !comment)) {
        return where + (byte > 0x7f ? "a byte past ASCII (" : "a control character (") + quoted(std::string_view(&c, 1)) + ")";
      }
    }
    const std::vector<std::string_view> w = words(line);
    if (lineNumber == 1) continue;  // "ply", checked above
    if (w.empty()) return where + "an empty line";
    // assimp ends an element's properties at the first line after them that is no property:
    // a comment too. A property after it it skips, and would read the rows without it.
    const auto endsTheProperties = [&] {
      if (!elements.empty() && propertiesEnd == 0) propertiesEnd = lineNumber;
    };
    if (w[0] == "comment" || w[0] == "obj_info") {
      endsTheProperties();
      continue;
    }
    if (w[0] == "format") {
      if (haveFormat) return where + "a second format line";
      if (w.size() != 3 || w[2] != "1.0" || (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian")) {
        return where + "the format is \"ascii\", \"binary_little_endian\" or \"binary_big_endian\", version 1.0";
      }
      haveFormat = true;
      binary = w[1] != "ascii";
      bigEndian = w[1] == "binary_big_endian";
      continue;
    }
    if (!haveFormat) return where + "the format line must come first";
    if (w[0] == "element") {
      std::uint64_t count = 0;
      if (w.size() != 3 || !parse(w[2], count) || count > 0xffffffffu) {
        return where + "an element is \"element NAME COUNT\" (COUNT below 2^32)";
      }
      // assimp reads the count after the names it knows; after any other name it reads the
      // name's leading digits as the count (none: 0 rows), and the rows after go astray.
      const std::string_view name = w[1];
      const bool known = name == "vertex" || name == "face" || name == "tristrips" || name == "edge" || name == "material";
      if (!known && (count > 0 || (name[0] >= '0' && name[0] <= '9'))) {
        return where + "an element \"" + std::string(name.substr(0, 40)) +
               "\" of rows: assimp reads rows of vertex, face, tristrips, edge and material elements only";
      }
      propertiesEnd = 0;
      // A second element of one name: assimp 5.2.5 sizes the vertex array for one of them and
      // writes both into it, past its end (fuzz_mesh_file, under valgrind).
      for (const Element& e : elements) {
        if (e.name == w[1]) return where + "a second element \"" + std::string(w[1].substr(0, 40)) + "\"";
      }
      elements.push_back({std::string(w[1]), count, 0, {}});
      continue;
    }
    if (w[0] == "property") {
      if (elements.empty()) return where + "a property before any element";
      Element& e = elements.back();
      if (propertiesEnd != 0) {
        return where + "a property of element \"" + e.name + "\" after line " + std::to_string(propertiesEnd) +
               ", which is none: assimp ends the element's properties there";
      }
      const std::string_view name = w.back();
      for (const Property& p : e.properties) {
        if (p.name == name) return where + "a second property \"" + std::string(name.substr(0, 40)) + "\" of element \"" + e.name + "\"";
      }
      const bool list = w.size() >= 2 && w[1] == "list";
      e.properties.push_back({std::string(name), std::string(list && w.size() == 5 ? w[3] : w.size() == 3 ? w[1] : ""),
                              std::string(list && w.size() == 5 ? w[2] : "")});
      if (w.size() >= 2 && w[1] == "list") {
        if (w.size() != 5 || !isIntegerType(w[2]) || scalarBytes(w[3]) == 0) {
          return where + "a list property is \"property list COUNT-TYPE ITEM-TYPE NAME\" (an integer count type)";
        }
        e.minimumRowBytes += scalarBytes(w[2]);
      } else {
        if (w.size() != 3 || scalarBytes(w[1]) == 0) return where + "a property is \"property TYPE NAME\" with a PLY type (float, int, uchar, ...)";
        e.minimumRowBytes += scalarBytes(w[1]);
      }
      continue;
    }
    if (w[0] == "end_header") {
      if (w.size() != 1) return where + "\"end_header\" stands alone on its line";
      break;
    }
    // Any other line after the format is skipped, as assimp skips it: Blender 2.47 wrote its
    // "Created by ..." line without the comment keyword (assimp's Wuson.ply).
    endsTheProperties();
  }
  if (!haveFormat) return std::string("PLY header: no format line");
  if (elements.empty()) return std::string("PLY header: no element");
  // Rows of nothing: assimp would read 2^64 - 1 of them, one by one.
  for (const Element& e : elements) {
    if (e.count > 0 && e.properties.empty()) return "PLY header: element \"" + e.name + "\" has rows but no property";
  }
  if (!binary) return head.size() == fileSize ? asciiBodyFault(head.substr(at), lineNumber + 1, elements) : std::nullopt;
  // Binary: at least each row's fixed bytes and list counts, element by element; taken from
  // what is left of the body, so that no count in the header can overflow a sum.
  const std::uint64_t body = fileSize > at ? fileSize - at : 0;
  std::uint64_t left = body;
  for (const Element& e : elements) {
    if (e.minimumRowBytes == 0) continue;
    if (e.count > left / e.minimumRowBytes) {
      std::string counts;
      for (const Element& f : elements) counts += (counts.empty() ? "" : ", ") + std::to_string(f.count) + " " + f.name;
      return "truncated PLY: its header declares " + counts + ", more than the " + std::to_string(body) +
             " bytes after the header can hold";
    }
    left -= e.count * e.minimumRowBytes;
  }
  return head.size() == fileSize ? binaryBodyFault(head.substr(at), elements, bigEndian) : std::nullopt;
}

namespace {

/// OFF's tokens: white space separates them, a '#' starts a comment to the line's end.
class OffTokens {
 public:
  explicit OffTokens(std::string_view text) : text_(text) {}
  std::optional<std::string_view> next() {
    for (;;) {
      while (at_ < text_.size() && (text_[at_] == ' ' || text_[at_] == '\t' || text_[at_] == '\r' || text_[at_] == '\n')) {
        if (text_[at_] == '\n') ++line_;
        ++at_;
      }
      if (at_ < text_.size() && text_[at_] == '#') {
        while (at_ < text_.size() && text_[at_] != '\n') ++at_;
        continue;
      }
      break;
    }
    if (at_ >= text_.size()) return std::nullopt;
    const std::size_t start = at_;
    while (at_ < text_.size() && text_[at_] != ' ' && text_[at_] != '\t' && text_[at_] != '\r' && text_[at_] != '\n') ++at_;
    return text_.substr(start, at_ - start);
  }
  /// The rest of the current line, for a vertex's optional colour or a face's.
  void skipLine() {
    while (at_ < text_.size() && text_[at_] != '\n') ++at_;
  }
  std::size_t line() const { return line_; }

 private:
  std::string_view text_;
  std::size_t at_ = 0, line_ = 1;
};

bool isNumber(std::string_view token) {
  double value = 0;
  return parse(token, value);
}

}  // namespace

namespace {

/// OFF's keyword: [ST][C][N][4]OFF.
bool isOffKeyword(std::string_view word) {
  if (word.starts_with("ST")) word.remove_prefix(2);
  if (word.starts_with("C")) word.remove_prefix(1);
  if (word.starts_with("N")) word.remove_prefix(1);
  if (word.starts_with("4")) word.remove_prefix(1);
  return word == "OFF";
}

}  // namespace

bool looksLikeOff(std::string_view head) {
  OffTokens tokens(head);
  const auto first = tokens.next();  // after comments and white space
  return first && isOffKeyword(*first);
}

std::optional<std::string> offFault(std::string_view bytes) {
  // The keyword is optional (Geomview's OFF); without it the file starts with the counts.
  OffTokens counts(bytes);
  OffTokens first = counts;
  const std::optional<std::string_view> word = first.next();
  if (!word) return std::string("an empty OFF file");
  const bool keyword = isOffKeyword(*word);
  bool normals = false, texture = false;
  if (keyword) {
    const std::string_view word = *counts.next();
    if (word.find('4') != std::string_view::npos) return std::nullopt;  // 4D: the reader's to refuse
    normals = word.find('N') != std::string_view::npos;
    texture = word.starts_with("ST");
    OffTokens peek = counts;
    if (const auto next = peek.next(); next && *next == "BINARY") return std::nullopt;  // left to the reader
  }
  std::uint64_t vertices = 0, faces = 0, edges = 0;
  const auto v = counts.next(), f = counts.next(), e = counts.next();
  if (!v || !f || !e || !parse(*v, vertices) || !parse(*f, faces) || !parse(*e, edges)) {
    return keyword ? std::string("OFF: the line after OFF is \"VERTICES FACES EDGES\", three counts")
                   : std::string("not an OFF file (neither the keyword OFF nor the counts \"VERTICES FACES EDGES\" start it)");
  }
  if (vertices > bytes.size() || faces > bytes.size()) {
    return "OFF: " + std::to_string(vertices) + " vertices and " + std::to_string(faces) + " faces cannot fit in " +
           std::to_string(bytes.size()) + " bytes";
  }
  const std::size_t perVertex = 3 + (normals ? 3 : 0) + (texture ? 2 : 0);
  for (std::uint64_t i = 0; i < vertices; ++i) {
    for (std::size_t k = 0; k < perVertex; ++k) {
      const auto token = counts.next();
      if (!token) return "OFF: the file ends in vertex " + std::to_string(i) + " of " + std::to_string(vertices);
      if (!isNumber(*token)) return "OFF, line " + std::to_string(counts.line()) + ": vertex " + std::to_string(i) + " has a non-number";
    }
    counts.skipLine();  // a colour, or whatever else a writer put after the coordinates
  }
  for (std::uint64_t i = 0; i < faces; ++i) {
    const auto n = counts.next();
    std::uint64_t corners = 0;
    if (!n) return "OFF: the file ends in face " + std::to_string(i) + " of " + std::to_string(faces);
    if (!parse(*n, corners) || corners == 0 || corners > bytes.size()) {
      return "OFF, line " + std::to_string(counts.line()) + ": face " + std::to_string(i) + " does not start with its corner count";
    }
    for (std::uint64_t k = 0; k < corners; ++k) {
      const auto token = counts.next();
      std::uint64_t index = 0;
      if (!token) return "OFF: the file ends in face " + std::to_string(i) + " of " + std::to_string(faces);
      if (!parse(*token, index) || index >= vertices) {
        return "OFF, line " + std::to_string(counts.line()) + ": face " + std::to_string(i) + " has a corner that is no vertex index below " +
               std::to_string(vertices);
      }
    }
    counts.skipLine();  // a face's colour, if any
  }
  return std::nullopt;
}

}  // namespace membrane::remesh::detail
