// The NPY reader on arbitrary bytes: a clear umf::Error or an array whose
// shape matches its data.
#include <cstdlib>

#include "fuzz_input_file.h"
#include "umf/core/npy.h"
#include "umf/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const umf::FloatArray a = umf::read_npy(umf::fuzz::input_file(data, size, ".npy"));
    size_t count = 1;
    for (auto d : a.shape) count *= static_cast<size_t>(d);
    if (count != a.data.size()) std::abort();
  } catch (const umf::Error&) {
  }
  return 0;
}
