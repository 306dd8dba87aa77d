#pragma once
// One error style at module boundaries: a function that can fail returns Result<T>, which holds
// either its value or an Error whose message a person can act on ("lamp.ies:14: expected 37
// vertical angles, found 36"). No exception crosses a module boundary; a library never returns
// a process exit code.

#include <string>
#include <utility>
#include <variant>

namespace roadlux {

struct Error {
  std::string message;
};

// Error text stays readable and bounded whatever went into it (DESIGN: error text is capped).
inline constexpr size_t kMaxErrorChars = 4096;
Error make_error(std::string message);

template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::in_place_index<0>, std::move(value)) {}  // NOLINT: implicit by design
  Result(Error e) : v_(std::in_place_index<1>, std::move(e)) {}      // NOLINT

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& operator*() & { return std::get<0>(v_); }
  const T& operator*() const& { return std::get<0>(v_); }
  T&& operator*() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &std::get<0>(v_); }
  const T* operator->() const { return &std::get<0>(v_); }
  const Error& error() const { return std::get<1>(v_); }
  // The error's text; empty when the result holds a value.
  const std::string& message() const { return ok() ? kNoMessage : std::get<1>(v_).message; }

 private:
  static inline const std::string kNoMessage;
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error e) : error_(std::move(e)), ok_(false) {}  // NOLINT
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }
  const std::string& message() const { return error_.message; }

 private:
  Error error_;
  bool ok_ = true;
};

}  // namespace roadlux
