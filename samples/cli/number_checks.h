// Checks of numeric options whose refusal says what is wanted. A lower bound:
// CLI11's NonNegativeNumber and PositiveNumber print the whole range of a
// double (up to 1.8e308, in full) when they refuse a value.
#pragma once

#include <sstream>
#include <string>
#include <utility>

#include <CLI/CLI.hpp>

#include "umf/core/error.h"

namespace umf::cli {

inline CLI::Validator at_least(double least) {
  std::ostringstream bound;
  bound << least;
  return CLI::Validator(
      [least, b = bound.str()](std::string& text) -> std::string {
        double value = 0.0;
        if (!CLI::detail::lexical_cast(text, value)) return "must be a number, got '" + text + "'";
        return value >= least ? std::string() : "must be at least " + b + ", got " + text;
      },
      "NUMBER >= " + bound.str());
}

// A whole number in [0, 2^64 - 1] written in digits: CLI11 alone turns "-1"
// and anything too large into 2^64 - 1 without a word.
inline CLI::Validator unsigned_64() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const bool digits = !text.empty() && text.size() <= 20 &&
                            text.find_first_not_of("0123456789") == std::string::npos;
        // 20 digits fit only up to 18446744073709551615.
        if (digits && (text.size() < 20 || text <= "18446744073709551615")) return {};
        return "must be a whole number from 0 to 18446744073709551615, got '" + text + "'";
      },
      "UINT64");
}

// "45,5" -> {45, 5}: P-Flow's low- and full-resolution steps, written as
// digits, a comma and digits, nothing else (no signs, spaces or fractions),
// with LOW >= 0 and HIGH >= 1. Throws InvalidArgument naming `option`.
inline std::pair<int, int> parse_step_pair(const std::string& option, const std::string& text) {
  const auto comma = text.find(',');
  auto whole = [](const std::string& digits, int& value) {
    if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos)
      return false;
    value = std::stoi(digits);
    return true;
  };
  int low = 0, high = 0;
  if (comma == std::string::npos || !whole(text.substr(0, comma), low) || !whole(text.substr(comma + 1), high) ||
      high < 1)
    throw InvalidArgument(option + " must be LOW,HIGH with LOW >= 0 and HIGH >= 1, got '" + text + "'");
  return {low, high};
}

}  // namespace umf::cli
