#include "core/error.h"

namespace stablegrasp::core {

void ThrowInputErrorUnless(bool condition, const std::string& message) {
  if (!condition) throw InputError(message);
}

}  // namespace stablegrasp::core
