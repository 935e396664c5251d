#include "config/text_check.h"

#include <cstdint>
#include <cstdio>
#include <vector>

namespace wallsync::config {
namespace {

// Length of the UTF-8 sequence starting at text[i], or 0 when it is invalid
// (overlong forms, surrogates and code points past U+10FFFF included).
std::size_t utf8_sequence(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b0 = byte(i);
  if (b0 < 0x80) return 1;
  std::size_t n = 0;
  std::uint32_t cp = 0;
  if ((b0 & 0xE0) == 0xC0) {
    n = 2;
    cp = b0 & 0x1Fu;
  } else if ((b0 & 0xF0) == 0xE0) {
    n = 3;
    cp = b0 & 0x0Fu;
  } else if ((b0 & 0xF8) == 0xF0) {
    n = 4;
    cp = b0 & 0x07u;
  } else
    return 0;
  if (i + n > text.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (byte(i + k) & 0x3Fu);
  }
  static constexpr std::uint32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp < kMin[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

}  // namespace

std::optional<Error> check_text(std::string_view text, const std::string& source) {
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    return make_error(ErrorCode::kInvalidInput, "the file is empty, expected a TOML cluster config",
                      {source, 1, 1});
  }
  int line = 1, column = 1;
  for (std::size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c == 0) {
      return make_error(ErrorCode::kInvalidInput,
                        "the file contains a NUL byte (binary data?), expected UTF-8 text",
                        {source, line, column});
    }
    const std::size_t n = utf8_sequence(text, i);
    if (n == 0) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", static_cast<unsigned>(c));
      return make_error(ErrorCode::kInvalidInput,
                        std::string("invalid UTF-8 byte ") + hex + ", expected UTF-8 text",
                        {source, line, column});
    }
    if (c == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
    i += n;
  }
  return std::nullopt;
}

namespace {

// Walks TOML text tracking just enough syntax to know whether a byte is part
// of a key: strings and comments are skipped, `[`/`{` of values are nested.
class KeyDepthScan {
 public:
  KeyDepthScan(std::string_view text, const std::string& source) : text_(text), source_(source) {}

  std::optional<Error> run() {
    while (i_ < text_.size()) {
      const char c = text_[i_];
      if (c == '\n') {
        next();
        if (nest_.empty()) start_key(true);
      } else if (c == '#') {
        while (i_ < text_.size() && text_[i_] != '\n') next();
      } else if (c == '"' || c == '\'') {
        skip_string(c);
      } else if (in_key_) {
        if (auto bad = key_byte(c)) return bad;
      } else {
        value_byte(c);
      }
    }
    return std::nullopt;
  }

 private:
  std::optional<Error> key_byte(char c) {
    if (c == '.' && ++dots_ >= kMaxKeyDepth)
      return make_error(ErrorCode::kInvalidInput,
                        "a key or table header of more than " + std::to_string(kMaxKeyDepth) +
                            " dotted parts, expected at most " + std::to_string(kMaxKeyDepth),
                        {source_, line_, column_});
    if (c == '[' && at_line_start_) {
      header_ = true;
    } else if (c == '=' || (c == ']' && header_)) {
      in_key_ = false;
    } else if (c == '}' && !nest_.empty() && nest_.back() == '{') {
      nest_.pop_back();  // an empty inline table
      in_key_ = false;
    }
    if (c != ' ' && c != '\t' && c != '[') at_line_start_ = false;
    next();
    return std::nullopt;
  }

  void value_byte(char c) {
    if (c == '[' || c == '{') {
      nest_.push_back(c);
      if (c == '{') start_key(false);
    } else if ((c == ']' || c == '}') && !nest_.empty()) {
      nest_.pop_back();
    } else if (c == ',' && !nest_.empty() && nest_.back() == '{') {
      start_key(false);
    }
    next();
  }

  void start_key(bool line_start) {
    in_key_ = true;
    header_ = false;
    at_line_start_ = line_start;
    dots_ = 0;
  }

  // A basic or literal string, one-line or multi-line (an unterminated one
  // runs to the end: toml++ names it).
  void skip_string(char quote) {
    at_line_start_ = false;
    const bool triple = text_.substr(i_, 3) == std::string(3, quote);
    for (int k = triple ? 3 : 1; k > 0; --k) next();
    while (i_ < text_.size()) {
      const char c = text_[i_];
      if (c == '\\' && quote == '"') {
        next();
        if (i_ < text_.size()) next();
      } else if (c == quote && (!triple || text_.substr(i_, 3) == std::string(3, quote))) {
        for (int k = triple ? 3 : 1; k > 0; --k) next();
        return;
      } else if (c == '\n' && !triple) {
        return;  // a one-line string ends with its line, for toml++ to report
      } else {
        next();
      }
    }
  }

  // One byte on; columns count code points, as check_text's do.
  void next() {
    const auto c = static_cast<unsigned char>(text_[i_]);
    if (c == '\n') {
      ++line_;
      column_ = 1;
    } else if ((c & 0xC0) != 0x80) {
      ++column_;
    }
    ++i_;
  }

  std::string_view text_;
  const std::string& source_;
  std::size_t i_ = 0;
  int line_ = 1, column_ = 1;
  bool in_key_ = true, header_ = false, at_line_start_ = true;
  int dots_ = 0;
  std::vector<char> nest_;  // '[' and '{' of the value being read
};

}  // namespace

std::optional<Error> check_key_depth(std::string_view text, const std::string& source) {
  return KeyDepthScan(text, source).run();
}

}  // namespace wallsync::config
