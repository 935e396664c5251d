// Typed, located reads from one toml++ table, used only by the loader's .cpp files.
//
// A TableReader is built with the full list of keys its table may hold and
// reports every other key at once ("unknown key … did you mean …"). Each
// read_* call checks type and range and leaves the output untouched (the
// default from config.h) when the key is absent or wrong. Errors are collected
// in Diagnostics, not thrown; the loader reports the first one in file order.
// Thread safety: a reader and its Diagnostics belong to one thread.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>
#include <glm/vec3.hpp>

#include "config/result.h"

namespace wallsync::config {

class Diagnostics {
 public:
  explicit Diagnostics(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }
  SourceLocation at(const toml::source_region& region) const;
  SourceLocation start() const { return SourceLocation{file_, 1, 1}; }
  void add(SourceLocation where, std::string message);
  // A missing key is located at its enclosing table, which says less than an
  // error at a key or value: it is reported only when there is no other.
  void add_missing(SourceLocation where, std::string message);
  bool empty() const { return errors_.empty() && missing_.empty(); }
  // The error at a key or value earliest in the file (ties: the one found
  // first), else the earliest missing key.
  Error first() const;

 private:
  std::string file_;
  std::vector<Error> errors_;
  std::vector<Error> missing_;
};

// A closed numeric interval, possibly open at either end, with a unit for messages.
struct Range {
  double lo;
  double hi;
  bool lo_open = false;
  bool hi_open = false;
  const char* unit = "";
  bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string describe() const;
};

enum class Need { kOptional, kRequired };

// A string value and where it was written.
struct LocatedString {
  std::string text;
  SourceLocation where;
};

class TableReader {
 public:
  // `path` names the table in messages ("display", "node[2]"); empty for the root.
  TableReader(const toml::table& table, std::string path, Diagnostics& diag,
              std::initializer_list<std::string_view> keys);

  const std::string& path() const { return path_; }
  std::string key_path(std::string_view key) const;
  SourceLocation where() const;                      // the table itself
  SourceLocation where(std::string_view key) const;  // the key's value, else the table
  bool has(std::string_view key) const { return table_.get(key) != nullptr; }
  Diagnostics& diag() const { return diag_; }

  // Each returns true when the key was present and valid.
  bool read_bool(std::string_view key, bool& out, Need need = Need::kOptional);
  bool read_int(std::string_view key, std::int64_t& out, std::int64_t lo, std::int64_t hi,
                const char* unit = "", Need need = Need::kOptional);
  template <typename T>
  bool read_int_as(std::string_view key, T& out, std::int64_t lo, std::int64_t hi,
                   const char* unit = "", Need need = Need::kOptional) {
    std::int64_t v = 0;
    if (!read_int(key, v, lo, hi, unit, need)) return false;
    out = static_cast<T>(v);
    return true;
  }
  bool read_double(std::string_view key, double& out, const Range& range,
                   Need need = Need::kOptional);
  bool read_string(std::string_view key, std::string& out, Need need = Need::kOptional,
                   bool allow_empty = false);
  // One of `choices` (name, value); a near miss gets a suggestion.
  template <typename E>
  bool read_choice(std::string_view key, E& out,
                   std::initializer_list<std::pair<std::string_view, E>> choices,
                   Need need = Need::kOptional) {
    std::vector<std::string_view> names;
    for (const auto& c : choices) names.push_back(c.first);
    std::string text;
    if (!read_string(key, text, need)) return false;
    for (const auto& c : choices) {
      if (c.first == text) {
        out = c.second;
        return true;
      }
    }
    bad_choice(key, text, names);
    return false;
  }
  // [x, y, z], every component finite and within `range`.
  bool read_vec3(std::string_view key, glm::dvec3& out, const Range& range,
                 Need need = Need::kOptional);
  // [a, b] of numbers within `range`.
  bool read_pair(std::string_view key, double& a, double& b, const Range& range,
                 Need need = Need::kOptional);
  // [a, b] of integers within [lo, hi].
  bool read_int_pair(std::string_view key, std::int64_t& a, std::int64_t& b, std::int64_t lo,
                     std::int64_t hi, const char* unit, Need need = Need::kOptional);
  // An array of strings, each with its location.
  bool read_string_list(std::string_view key, std::vector<LocatedString>& out,
                        Need need = Need::kOptional);

  // A sub-table (nullptr when absent or of the wrong type, which is reported).
  const toml::table* table(std::string_view key, Need need = Need::kOptional);
  // An array of tables ([[key]]); empty when absent or wrong (reported).
  std::vector<const toml::table*> table_array(std::string_view key, Need need = Need::kOptional);

  void fail(std::string_view key, std::string message);  // error at the key's value
  // "KEY = \"text\" is not a known value (did you mean …), expected one of …".
  void bad_choice(std::string_view key, const std::string& text,
                  const std::vector<std::string_view>& names);

 private:
  const toml::node* get(std::string_view key, Need need, const char* expected);
  void wrong_type(std::string_view key, const toml::node& node, const char* expected);
  bool number_in(const std::string& name, const toml::node& node, double& out, const Range& range);

  const toml::table& table_;
  std::string path_;
  Diagnostics& diag_;
};

// "42", "0.065", "nan", "inf" for messages.
std::string format_number(double v);
const char* type_name(const toml::node& node);

}  // namespace wallsync::config
