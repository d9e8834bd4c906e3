// Helpers shared by the torch-free C++ tests: a per-process scratch folder.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace umf::test {

// /tmp/umf_test_<suite>_<pid>, created on first use.
inline std::filesystem::path scratch_dir(const std::string& suite) {
  std::filesystem::path p = std::filesystem::temp_directory_path() / ("umf_test_" + suite + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(p);
  return p;
}

// Writes `text` to a file of the scratch folder and returns its path.
inline std::string write_scratch_text(const std::string& suite, const std::string& name, const std::string& text) {
  std::string path = (scratch_dir(suite) / name).string();
  std::ofstream(path) << text;
  return path;
}

}  // namespace umf::test
