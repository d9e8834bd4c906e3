// Reading and writing NumPy .npy files (format versions 1-3), the on-disk
// format of HumanML3D and InterHuman.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "umf/atomic_file.h"

namespace umf {

// A dense C-order float array with its shape.
struct FloatArray {
  std::vector<int64_t> shape;
  std::vector<float> data;

  int64_t dim(size_t i) const { return shape.at(i); }
  int64_t rows() const { return shape.empty() ? 0 : shape[0]; }
  // Elements per leading index.
  int64_t row_size() const;
  float* row(int64_t i) { return data.data() + i * row_size(); }
  const float* row(int64_t i) const { return data.data() + i * row_size(); }
};

// Reads a little- or big-endian float32/float64/int32/int64/uint8 array in C
// order and converts it to float. Throws DataError naming the file for a
// missing file, bad magic, unsupported dtype, Fortran order or truncation.
FloatArray read_npy(const std::string& path);

// Writes float32, C order, format version 1.0. Writes to a temporary file and
// renames it, so a failure leaves no partial file.
void write_npy(const std::string& path, const FloatArray& array);


}  // namespace umf
