// A lower bound for numeric options whose refusal says what is wanted:
// CLI11's NonNegativeNumber and PositiveNumber print the whole range of a
// double (up to 1.8e308, in full) when they refuse a value.
#pragma once

#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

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

}  // namespace umf::cli
