// The BVH reader (the project's scanner, then Assimp) and the mapping onto
// SMPL-22 on arbitrary text: a clear umf::Error, never a crash.
#include "fuzz_input_file.h"
#include "umf/error.h"
#include "umf/retarget/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const umf::BvhClip clip = umf::read_bvh(umf::fuzz::input_file(data, size, ".bvh"));
    umf::map_to_smpl22(clip, {}, nullptr);
  } catch (const umf::Error&) {
  }
  return 0;
}
