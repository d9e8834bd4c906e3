// One error policy for the whole project: every failure caused by a file or by
// user input throws umf::Error whose message names the file (or the input)
// and the problem. Nothing is written or returned half-done.
#pragma once

#include <stdexcept>
#include <string>

namespace umf {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A data file that cannot be read or does not match its documented format.
class DataError : public Error {
 public:
  DataError(const std::string& path, const std::string& problem) : Error(path + ": " + problem) {}
};

// Bad arguments from a caller (agents < 1, empty prompt, ...).
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

}  // namespace umf
