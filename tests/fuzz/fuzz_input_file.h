// The bytes of one fuzz input as a file, for readers that take a path: one
// file per process in /dev/shm (memory), rewritten for every input.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <fstream>
#include <string>

namespace umf::fuzz {

inline std::string input_file(const uint8_t* data, size_t size, const std::string& extension) {
  const std::string path = "/dev/shm/umf_fuzz_" + std::to_string(::getpid()) + extension;
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data),
                                                                 static_cast<std::streamsize>(size));
  return path;
}

}  // namespace umf::fuzz
