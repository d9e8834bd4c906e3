// The model-file reader on arbitrary bytes: a clear umf::Error or a file whose
// every tensor lies inside it, never a crash or an out-of-bounds read.
#include <cstring>

#include "fuzz_input_file.h"
#include "umf/core/tensor_file.h"
#include "umf/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto file = umf::TensorFile::open(umf::fuzz::input_file(data, size, ".umf"), "umf-model");
    volatile unsigned char sum = 0;
    for (const auto& [name, record] : file.tensors())
      for (size_t i = 0; i < record.bytes; ++i) sum = static_cast<unsigned char>(sum + static_cast<unsigned char>(record.data[i]));
  } catch (const umf::Error&) {
  }
  return 0;
}
