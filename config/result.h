// Expected failures as values (STYLE.md point 5).
//
// `Error` carries a code, a human message and where it came from: a source
// location for configs and input files, or a node name and frame for the
// network. `Result<T>` is either a T or an Error. Neither throws; calling
// value() on an error (or error() on a value) is a bug and aborts.
// Thread safety: plain values, safe to copy between threads.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace wallsync {

enum class ErrorCode {
  kInvalidInput,   // bad config, bad file, bad command-line value (exit 2)
  kRefused,        // a peer refused us or we refused a peer
  kTimeout,
  kProtocol,       // malformed wire data
  kIo,             // file or socket failure (exit 1)
  kUnavailable,    // e.g. no GL context could be created
};

struct SourceLocation {
  std::string file;  // empty when not from a file
  int line = 0;      // 1-based; 0 when unknown
  int column = 0;    // 1-based; 0 when unknown
};

struct Error {
  ErrorCode code = ErrorCode::kInvalidInput;
  std::string message;
  SourceLocation where;

  // "FILE:LINE:COL: error: message" (parts that are unknown are left out),
  // always one line: control bytes (a newline in a file name) become \xNN.
  std::string to_string() const {
    std::string out;
    const auto add = [&out](const std::string& text) {
      for (const char ch : text) {
        const auto c = static_cast<unsigned char>(ch);
        if (c >= 0x20 && c != 0x7f) {
          out += ch;
          continue;
        }
        constexpr char kHex[] = "0123456789abcdef";
        out += "\\x";
        out += kHex[c >> 4];
        out += kHex[c & 0xf];
      }
    };
    if (!where.file.empty()) {
      add(where.file);
      if (where.line > 0) {
        out += ':' + std::to_string(where.line);
        if (where.column > 0) out += ':' + std::to_string(where.column);
      }
      out += ": ";
    }
    out += "error: ";
    add(message);
    return out;
  }
};

inline Error make_error(ErrorCode code, std::string message, SourceLocation where = {}) {
  return Error{code, std::move(message), std::move(where)};
}

template <typename T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  const T& value() const& { check(ok(), "value() on an error"); return std::get<0>(v_); }
  T& value() & { check(ok(), "value() on an error"); return std::get<0>(v_); }
  T&& value() && { check(ok(), "value() on an error"); return std::get<0>(std::move(v_)); }
  const Error& error() const { check(!ok(), "error() on a value"); return std::get<1>(v_); }

  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }

 private:
  static void check(bool cond, const char* what) {
    if (!cond) {
      std::fprintf(stderr, "wallsync: bug: Result::%s\n", what);
      std::abort();
    }
  }
  std::variant<T, Error> v_;
};

// Result<void>: success or an Error.
class Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)) {}  // NOLINT: implicit by design
  bool ok() const { return !error_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Error& error() const {
    if (!error_) {
      std::fprintf(stderr, "wallsync: bug: Status::error() on success\n");
      std::abort();
    }
    return *error_;
  }

 private:
  std::optional<Error> error_;
};

}  // namespace wallsync
