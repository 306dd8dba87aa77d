#include "roadlux/support/error.hpp"

namespace roadlux {

Error make_error(std::string message) {
  if (message.size() > kMaxErrorChars) {
    message.resize(kMaxErrorChars);
    message += " [...]";
  }
  return Error{std::move(message)};
}

}  // namespace roadlux
