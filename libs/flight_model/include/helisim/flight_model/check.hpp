#pragma once
/// @file check.hpp
/// Invariant checks that stay on in every build type (no assert(), which Release compiles out): a broken invariant
/// is a programming error of the caller, reported as std::logic_error "file:line: what" (the command line exits 1
/// with it, never 2, which is for bad input).

#include <stdexcept>
#include <string>

#define HELISIM_CHECK(condition, what)                                                                      \
  do {                                                                                                     \
    if (!(condition))                                                                                      \
      throw std::logic_error(std::string(__FILE__) + ":" + std::to_string(__LINE__) + ": " + (what));     \
  } while (false)
