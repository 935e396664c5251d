#include "config/toml_reader.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "config/key_suggest.h"

namespace wallsync::config {

namespace {

// Messages are one line: control bytes from keys or strings are escaped, and
// a message made long by a long value keeps its start (the key) and its end
// (what was expected) around an ellipsis.
std::string one_line(std::string_view text) {
  constexpr std::size_t kKeep = 240;
  std::string shortened;
  if (text.size() > 2 * kKeep + 40) {
    std::size_t head = kKeep, tail = text.size() - kKeep;
    while (head > 0 && (static_cast<unsigned char>(text[head]) & 0xC0) == 0x80)
      --head;  // whole UTF-8
    while (tail < text.size() && (static_cast<unsigned char>(text[tail]) & 0xC0) == 0x80) ++tail;
    shortened = std::string(text.substr(0, head)) + "…(" + std::to_string(tail - head) +
                " bytes left out)…" + std::string(text.substr(tail));
    text = shortened;
  }
  std::string out;
  out.reserve(text.size());
  for (char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(c));
      out += buf;
    } else {
      out += ch;
    }
  }
  return out;
}

bool is_number(const toml::node& node) {
  return node.is_integer() || node.is_floating_point();
}

double number_of(const toml::node& node) {
  if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
  return node.as_floating_point()->get();
}

}  // namespace

std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  // Whole numbers as written by people ("1000", not "1e+03").
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  // Otherwise the shortest form that reads back to the same double.
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

const char* type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table:
      return "table";
    case toml::node_type::array:
      return "array";
    case toml::node_type::string:
      return "string";
    case toml::node_type::integer:
      return "integer";
    case toml::node_type::floating_point:
      return "float";
    case toml::node_type::boolean:
      return "boolean";
    case toml::node_type::date:
      return "date";
    case toml::node_type::time:
      return "time";
    case toml::node_type::date_time:
      return "date-time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
}

SourceLocation Diagnostics::at(const toml::source_region& region) const {
  if (region.begin.line == 0) return start();
  return SourceLocation{file_, static_cast<int>(region.begin.line),
                        static_cast<int>(std::max<toml::source_index>(region.begin.column, 1))};
}

void Diagnostics::add(SourceLocation where, std::string message) {
  errors_.push_back(make_error(ErrorCode::kInvalidInput, one_line(message), std::move(where)));
}

void Diagnostics::add_missing(SourceLocation where, std::string message) {
  missing_.push_back(make_error(ErrorCode::kInvalidInput, one_line(message), std::move(where)));
}

Error Diagnostics::first() const {
  const auto earlier = [](const Error& a, const Error& b) {
    if (a.where.line != b.where.line) return a.where.line < b.where.line;
    return a.where.column < b.where.column;
  };
  const std::vector<Error>& pool = errors_.empty() ? missing_ : errors_;
  return *std::min_element(pool.begin(), pool.end(), earlier);
}

std::string Range::describe() const {
  std::string out = "a number ";
  if (std::isinf(hi)) {
    out += lo_open ? "> " : ">= ";
    out += format_number(lo);
  } else {
    out += "in ";
    out += lo_open ? '(' : '[';
    out += format_number(lo) + ", " + format_number(hi);
    out += hi_open ? ')' : ']';
  }
  if (*unit != '\0') {
    out += ' ';
    out += unit;
  }
  return out;
}

TableReader::TableReader(const toml::table& table, std::string path, Diagnostics& diag,
                         std::initializer_list<std::string_view> keys)
    : table_(table), path_(std::move(path)), diag_(diag) {
  const std::vector<std::string_view> known(keys);
  for (auto&& [key, node] : table_) {
    (void)node;
    const std::string_view name = key.str();
    if (std::find(known.begin(), known.end(), name) != known.end()) continue;
    std::string message = "unknown key '" + key_path(name) + "'";
    if (auto best = closest_match(name, known)) message += " (did you mean '" + *best + "'?)";
    message += ", expected one of " + join_names(known, known.size());
    diag_.add(diag_.at(key.source()), std::move(message));
  }
}

std::string TableReader::key_path(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

SourceLocation TableReader::where() const {
  if (path_.empty()) return diag_.start();  // the root table has no header
  return diag_.at(table_.source());
}

SourceLocation TableReader::where(std::string_view key) const {
  if (const toml::node* node = table_.get(key)) return diag_.at(node->source());
  return where();
}

void TableReader::fail(std::string_view key, std::string message) {
  diag_.add(where(key), std::move(message));
}

const toml::node* TableReader::get(std::string_view key, Need need, const char* expected) {
  const toml::node* node = table_.get(key);
  if (!node && need == Need::kRequired) {
    diag_.add_missing(where(),
                      "missing required key '" + key_path(key) + "', expected " + expected);
  }
  return node;
}

void TableReader::wrong_type(std::string_view key, const toml::node& node, const char* expected) {
  diag_.add(diag_.at(node.source()),
            key_path(key) + " has type " + type_name(node) + ", expected " + expected);
}

void TableReader::bad_choice(std::string_view key, const std::string& text,
                             const std::vector<std::string_view>& names) {
  std::string message = key_path(key) + " = \"" + text + "\" is not a known value";
  if (auto best = closest_match(text, names)) message += " (did you mean '" + *best + "'?)";
  message += ", expected one of ";
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) message += ", ";
    message += '"';
    message += names[i];
    message += '"';
  }
  fail(key, std::move(message));
}

bool TableReader::read_bool(std::string_view key, bool& out, Need need) {
  const toml::node* node = get(key, need, "true or false");
  if (!node) return false;
  if (const auto* b = node->as_boolean()) {
    out = b->get();
    return true;
  }
  wrong_type(key, *node, "true or false");
  return false;
}

bool TableReader::read_int(std::string_view key, std::int64_t& out, std::int64_t lo,
                           std::int64_t hi, const char* unit, Need need) {
  std::string expected = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (*unit != '\0') expected += std::string(" ") + unit;
  const toml::node* node = get(key, need, expected.c_str());
  if (!node) return false;
  const auto* i = node->as_integer();
  if (!i) {
    wrong_type(key, *node, expected.c_str());
    return false;
  }
  const std::int64_t v = i->get();
  if (v < lo || v > hi) {
    diag_.add(diag_.at(node->source()),
              key_path(key) + " = " + std::to_string(v) + " is out of range, expected " + expected);
    return false;
  }
  out = v;
  return true;
}

bool TableReader::number_in(const std::string& name, const toml::node& node, double& out,
                            const Range& range) {
  const std::string expected = range.describe();
  if (!is_number(node)) {
    diag_.add(diag_.at(node.source()),
              name + " has type " + type_name(node) + ", expected " + expected);
    return false;
  }
  const double v = number_of(node);
  if (!std::isfinite(v)) {
    diag_.add(diag_.at(node.source()),
              name + " = " + format_number(v) + " is not a finite number, expected " + expected);
    return false;
  }
  if (!range.contains(v)) {
    diag_.add(diag_.at(node.source()),
              name + " = " + format_number(v) + " is out of range, expected " + expected);
    return false;
  }
  out = v;
  return true;
}

bool TableReader::read_double(std::string_view key, double& out, const Range& range, Need need) {
  const toml::node* node = get(key, need, range.describe().c_str());
  if (!node) return false;
  return number_in(key_path(key), *node, out, range);
}

bool TableReader::read_string(std::string_view key, std::string& out, Need need, bool allow_empty) {
  const char* expected = allow_empty ? "a string" : "a non-empty string";
  const toml::node* node = get(key, need, expected);
  if (!node) return false;
  const auto* s = node->as_string();
  if (!s) {
    wrong_type(key, *node, expected);
    return false;
  }
  if (!allow_empty && s->get().empty()) {
    fail(key, key_path(key) + " is empty, expected " + expected);
    return false;
  }
  // A NUL would cut the value short where it becomes a path, a command or a C string.
  if (s->get().find('\0') != std::string::npos) {
    fail(key, key_path(key) + " contains a NUL character (\\u0000), expected text without one");
    return false;
  }
  out = s->get();
  return true;
}

bool TableReader::read_vec3(std::string_view key, glm::dvec3& out, const Range& range, Need need) {
  const std::string expected = "[x, y, z], each " + range.describe();
  const toml::node* node = get(key, need, expected.c_str());
  if (!node) return false;
  const auto* array = node->as_array();
  if (!array) {
    wrong_type(key, *node, expected.c_str());
    return false;
  }
  if (array->size() != 3) {
    fail(key, key_path(key) + " has " + std::to_string(array->size()) + " elements, expected " +
                  expected);
    return false;
  }
  glm::dvec3 v{0.0};
  bool ok = true;
  for (int i = 0; i < 3; ++i) {
    const std::string name = key_path(key) + "[" + std::to_string(i) + "]";
    ok = number_in(name, *array->get(static_cast<std::size_t>(i)), v[i], range) && ok;
  }
  if (ok) out = v;
  return ok;
}

bool TableReader::read_pair(std::string_view key, double& a, double& b, const Range& range,
                            Need need) {
  const std::string expected = "[a, b], each " + range.describe();
  const toml::node* node = get(key, need, expected.c_str());
  if (!node) return false;
  const auto* array = node->as_array();
  if (!array) {
    wrong_type(key, *node, expected.c_str());
    return false;
  }
  if (array->size() != 2) {
    fail(key, key_path(key) + " has " + std::to_string(array->size()) + " elements, expected " +
                  expected);
    return false;
  }
  double v[2] = {0.0, 0.0};
  bool ok = true;
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string name = key_path(key) + "[" + std::to_string(i) + "]";
    ok = number_in(name, *array->get(i), v[i], range) && ok;
  }
  if (ok) {
    a = v[0];
    b = v[1];
  }
  return ok;
}

bool TableReader::read_int_pair(std::string_view key, std::int64_t& a, std::int64_t& b,
                                std::int64_t lo, std::int64_t hi, const char* unit, Need need) {
  std::string each = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (*unit != '\0') each += std::string(" ") + unit;
  const std::string expected = "[a, b], each " + each;
  const toml::node* node = get(key, need, expected.c_str());
  if (!node) return false;
  const auto* array = node->as_array();
  if (!array) {
    wrong_type(key, *node, expected.c_str());
    return false;
  }
  if (array->size() != 2) {
    fail(key, key_path(key) + " has " + std::to_string(array->size()) + " elements, expected " +
                  expected);
    return false;
  }
  std::int64_t v[2] = {0, 0};
  bool ok = true;
  for (std::size_t i = 0; i < 2; ++i) {
    const toml::node& element = *array->get(i);
    const std::string name = key_path(key) + "[" + std::to_string(i) + "]";
    if (const auto* n = element.as_integer()) {
      v[i] = n->get();
      if (v[i] < lo || v[i] > hi) {
        diag_.add(diag_.at(element.source()),
                  name + " = " + std::to_string(v[i]) + " is out of range, expected " + each);
        ok = false;
      }
    } else {
      diag_.add(diag_.at(element.source()),
                name + " has type " + type_name(element) + ", expected " + each);
      ok = false;
    }
  }
  if (ok) {
    a = v[0];
    b = v[1];
  }
  return ok;
}

bool TableReader::read_string_list(std::string_view key, std::vector<LocatedString>& out,
                                   Need need) {
  const char* expected = "an array of strings";
  const toml::node* node = get(key, need, expected);
  if (!node) return false;
  const auto* array = node->as_array();
  if (!array) {
    wrong_type(key, *node, expected);
    return false;
  }
  bool ok = true;
  std::vector<LocatedString> items;
  for (std::size_t i = 0; i < array->size(); ++i) {
    const toml::node& element = *array->get(i);
    if (const auto* s = element.as_string()) {
      items.push_back({s->get(), diag_.at(element.source())});
    } else {
      diag_.add(diag_.at(element.source()), key_path(key) + "[" + std::to_string(i) +
                                                "] has type " + type_name(element) +
                                                ", expected a string");
      ok = false;
    }
  }
  if (ok) out = std::move(items);
  return ok;
}

const toml::table* TableReader::table(std::string_view key, Need need) {
  const toml::node* node = get(key, need, "a table");
  if (!node) return nullptr;
  if (const auto* t = node->as_table()) return t;
  wrong_type(key, *node, "a table");
  return nullptr;
}

std::vector<const toml::table*> TableReader::table_array(std::string_view key, Need need) {
  std::vector<const toml::table*> out;
  const char* expected = "an array of tables ([[...]])";
  const toml::node* node = get(key, need, expected);
  if (!node) return out;
  const auto* array = node->as_array();
  if (!array) {
    wrong_type(key, *node, expected);
    return out;
  }
  for (std::size_t i = 0; i < array->size(); ++i) {
    const toml::node& element = *array->get(i);
    if (const auto* t = element.as_table()) {
      out.push_back(t);
    } else {
      diag_.add(diag_.at(element.source()), key_path(key) + "[" + std::to_string(i) +
                                                "] has type " + type_name(element) +
                                                ", expected a table");
    }
  }
  return out;
}

}  // namespace wallsync::config
