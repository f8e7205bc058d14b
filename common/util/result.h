#pragma once
// Explicit error results: every fallible operation (parsing, file and network
// I/O, validation) returns Result<T> or Status instead of throwing, so callers
// see in the signature that something can go wrong and must say what to do.

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace posewatch {

struct Error {
  std::string message;
};

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}
  Result(Error error) : v_(std::move(error)) {}

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)) {}
  static Status Ok() { return {}; }

  bool ok() const { return !error_.has_value(); }
  explicit operator bool() const { return ok(); }
  const Error& error() const { return *error_; }

 private:
  std::optional<Error> error_;
};

// Prefixes an error with where it happened ("file.bvh: ...").
inline Error WithContext(const std::string& where, const Error& e) {
  return Error{where + ": " + e.message};
}

}  // namespace posewatch
