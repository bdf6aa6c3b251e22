#pragma once
/// @file Typed errors for broken inputs (corrupt files, invalid parameters). Expected outcomes such
/// as "no force-closure grasp" are values in results, never exceptions (STYLE.md, rule 3).

#include <stdexcept>
#include <string>

namespace stablegrasp::core {

/// A user-supplied input (file, parameter) is unusable. The message says what and how to fix it.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

/// Throws InputError(message) unless `condition` holds.
void ThrowInputErrorUnless(bool condition, const std::string& message);

}  // namespace stablegrasp::core
