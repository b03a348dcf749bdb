// SPDX-License-Identifier: GPL-2.0-or-later
#pragma once
#include <stdexcept>

namespace trephine {
/// Error raised by readers, writers, parsers and validators. The message names the thing (file,
/// value, option) and the problem, ready to show to a user; boundaries (CLI verbs, Qt slots)
/// catch it, so it never crosses the Qt event loop.
class Error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};
} // namespace trephine
