// The scene reader on arbitrary text: a clear umf::Error or a scene that
// passes validation and writes back.
#include <string>

#include "umf/error.h"
#include "umf/retarget/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const umf::Scene scene = umf::scene_from_json(std::string(reinterpret_cast<const char*>(data), size), "fuzz");
    umf::scene_to_json(scene);
  } catch (const umf::Error&) {
  }
  return 0;
}
