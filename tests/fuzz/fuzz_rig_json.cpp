// The rig reader on arbitrary JSON text: a clear umf::Error or a valid rig.
#include "fuzz_input_file.h"
#include "umf/error.h"
#include "umf/retarget/rig_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    umf::read_rig(umf::fuzz::input_file(data, size, ".json"));
  } catch (const umf::Error&) {
  }
  return 0;
}
