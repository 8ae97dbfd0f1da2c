#pragma once
// Shared by protocol/ and the coordinator's request checks: reading JSON objects field by field
// with errors that name the field's path ("scene.material.tension: must be a number > 0, got -1").
// Every error is a FieldError: the path travels as data (the API reports it as its own field),
// and what() reads "<path>: <problem>" for messages to users.

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace membrane::protocol::json_fields {

using nlohmann::json;

/// A field's fault. A std::invalid_argument (the caller's mistake), so code that only reports
/// it needs no more than what().
class FieldError : public std::invalid_argument {
 public:
  FieldError(const std::string& path, const std::string& problem) : FieldError(path + ": " + problem, path, problem) {}

  /// "scene.material.tension", "body.peers[2]", "poke"; the root is whatever the reader was given.
  const std::string& path() const noexcept { return path_; }
  /// The message without the path: "must be a number > 0, got -1".
  const std::string& problem() const noexcept { return problem_; }

 protected:
  /// A subclass that says more in what() (SceneError: the file's name first).
  FieldError(const std::string& message, std::string path, std::string problem)
      : std::invalid_argument(message), path_(std::move(path)), problem_(std::move(problem)) {}

 private:
  std::string path_;
  std::string problem_;
};

[[noreturn]] inline void fieldError(std::string_view path, std::string_view what) {
  throw FieldError(std::string(path), std::string(what));
}

/// Shortest text that reads back as the same double.
inline std::string formatNumber(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char text[32];
  const auto result = std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

/// A JSON value as it appears in a message, cut short if long.
inline std::string describe(const json& value) {
  std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  constexpr std::size_t kLimit = 60;
  if (text.size() > kLimit) text = text.substr(0, kLimit) + "...";
  return text;
}

/// path.key, or path["key"] when the key is not a plain identifier (a hostile unknown field).
inline std::string childPath(std::string_view path, std::string_view key) {
  bool plain = !key.empty();
  for (char ch : key) {
    const bool word = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_';
    plain = plain && word;
  }
  if (plain) return std::string(path) + "." + std::string(key);
  return std::string(path) + "[" + describe(json(std::string(key))) + "]";
}

inline std::string indexPath(std::string_view path, std::size_t index) {
  return std::string(path) + "[" + std::to_string(index) + "]";
}

/// An integer as JSON Schema sees one: any number with no fractional part (6 and 6.0).
inline std::optional<std::int64_t> asInteger(const json& value) {
  if (value.is_number_integer() && !value.is_number_unsigned()) return value.get<std::int64_t>();
  if (value.is_number_unsigned()) {
    const auto u = value.get<std::uint64_t>();
    if (u > std::uint64_t(std::numeric_limits<std::int64_t>::max())) return std::nullopt;
    return std::int64_t(u);
  }
  if (value.is_number_float()) {
    const double d = value.get<double>();
    // 2^63 is exactly representable; anything at or beyond it does not fit.
    if (!std::isfinite(d) || std::trunc(d) != d || d < -9223372036854775808.0 || d >= 9223372036854775808.0) {
      return std::nullopt;
    }
    return std::int64_t(d);
  }
  return std::nullopt;
}

/// An integer in lo..hi; a hi of INT_MAX or more is only what the field's type holds, and the
/// message then says ">= lo".
inline std::int64_t readInteger(const json& value, std::string_view path, std::int64_t lo, std::int64_t hi) {
  const std::optional<std::int64_t> integer = asInteger(value);
  if (!integer || *integer < lo || *integer > hi) {
    const std::string range = hi >= std::numeric_limits<int>::max()
                                  ? ">= " + std::to_string(lo)
                                  : "from " + std::to_string(lo) + " to " + std::to_string(hi);
    fieldError(path, "must be an integer " + range + ", got " + describe(value));
  }
  return *integer;
}

inline double readNumber(const json& value, std::string_view path) {
  if (!value.is_number()) fieldError(path, "must be a number, got " + describe(value));
  const double d = value.get<double>();
  if (!std::isfinite(d)) fieldError(path, "must be a finite number, got " + formatNumber(d));
  return d;
}

/// A number > 0 (strict) or >= 0.
inline double readPositive(const json& value, std::string_view path, bool strict) {
  const double d = value.is_number() ? value.get<double>() : std::numeric_limits<double>::quiet_NaN();
  if (!value.is_number() || !std::isfinite(d) || (strict ? !(d > 0) : !(d >= 0))) {
    fieldError(path, std::string("must be a number ") + (strict ? "> 0" : ">= 0") + ", got " + describe(value));
  }
  return d;
}

inline bool readBoolean(const json& value, std::string_view path) {
  if (!value.is_boolean()) fieldError(path, "must be true or false, got " + describe(value));
  return value.get<bool>();
}

inline std::string readString(const json& value, std::string_view path, bool allowEmpty = true) {
  if (!value.is_string()) fieldError(path, "must be a string, got " + describe(value));
  std::string text = value.get<std::string>();
  if (!allowEmpty && text.empty()) fieldError(path, "must not be empty");
  return text;
}

/// One of a fixed set of names, e.g. enum spellings; returns its index in `names`.
inline std::size_t readChoice(const json& value, std::string_view path, std::string_view what,
                              const std::vector<std::string_view>& names) {
  std::string list;
  for (std::string_view name : names) list += (list.empty() ? "" : ", ") + std::string(name);
  if (!value.is_string()) fieldError(path, "must be a string (one of " + list + "), got " + describe(value));
  const std::string text = value.get<std::string>();
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (text == names[i]) return i;
  }
  fieldError(path, "unknown " + std::string(what) + " " + describe(value) + " (one of " + list + ")");
}

inline const json& readArray(const json& value, std::string_view path) {
  if (!value.is_array()) fieldError(path, "must be an array, got " + describe(value));
  return value;
}

/// Reads one JSON object: ask for each known field, then finish() rejects the others.
class ObjectReader {
 public:
  ObjectReader(const json& object, std::string path) : object_(object), path_(std::move(path)) {
    if (!object_.is_object()) fieldError(path_, "must be an object, got " + describe(object_));
  }

  const std::string& path() const { return path_; }
  std::string pathOf(std::string_view key) const { return childPath(path_, key); }

  const json* optional(std::string_view key) {
    known_.emplace_back(key);
    const auto found = object_.find(key);
    return found == object_.end() ? nullptr : &*found;
  }

  const json& required(std::string_view key) {
    const json* value = optional(key);
    if (value == nullptr) fieldError(pathOf(key), "missing (required)");
    return *value;
  }

  /// FieldError "<path>.<key>: unknown field" for the first field not asked for.
  void finish() const {
    for (const auto& [key, value] : object_.items()) {
      bool known = false;
      for (std::string_view name : known_) known = known || key == name;
      if (!known) {
        std::string list;
        for (std::string_view name : known_) list += (list.empty() ? "" : ", ") + std::string(name);
        fieldError(pathOf(key), "unknown field (known: " + list + ")");
      }
    }
  }

 private:
  const json& object_;
  std::string path_;
  std::vector<std::string_view> known_;
};

}  // namespace membrane::protocol::json_fields
