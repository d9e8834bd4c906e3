// From a generated Scene to files on disk: rotations solved from every
// agent's joints (the predicted rotations as hints), feet locked during the
// predicted contacts, optionally retargeted onto a character rig, then written
// as JSON, BVH, FBX or glTF. The CLI (`umf generate --out`, `umf export`), the
// Python module and the Blender add-on all come through here.
//
//   umf::ExportOptions options;          // SMPL-22 skeleton, feet locked, Y up
//   options.rig = "character.fbx";       // optional: retarget onto this rig
//   auto files = umf::export_scene(scene, "out/scene.fbx", options);
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "umf/retarget/rig.h"
#include "umf/retarget/scene.h"

namespace umf {

enum class ExportFormat { kJson, kBvh, kFbx, kGltf };

// By extension: .json, .bvh, .fbx, .gltf/.glb (any case). Throws
// InvalidArgument naming the path and the supported extensions otherwise.
ExportFormat export_format_for(const std::string& path);

struct ExportOptions {
  std::string rig;             // empty: the SMPL-22 skeleton; else a rig file (read_rig) to retarget onto
  std::shared_ptr<const Rig> rig_data;  // a rig already in memory (e.g. from Blender); wins over `rig`
  std::string bone_map = "auto";  // with a rig: "auto", a preset name, or a .json map file
  bool in_place = false;       // no horizontal root motion
  bool lock_feet = true;       // plant feet during contacts (predicted, else detected)
  float smoothing = 0.5f;      // solver's zero-phase smoothing, in frames
  bool z_up = false;           // BVH and FBX: turn the world so that Z is up
  bool bvh_centimetres = false;
};

// One agent's motion as rotations for export: its joints solved (smoothing,
// lock_feet), unless its own rotations already reproduce its joints within
// 1 mm on one skeleton (a scene from `umf generate`, which solves and locks):
// then it is taken as it is.
RotationMotion export_motion(const AgentMotion& agent, const ExportOptions& options);

// Every agent as a rig animation named after the agent (export_motion, then
// the SMPL rig or a retarget), ready for a writer.
// Throws DataError for a bad scene or rig file, InvalidArgument for a bone map
// that does not fit the rig.
std::vector<RigAnimation> scene_animations(const Scene& scene, const ExportOptions& options);

// Everything export_scene would refuse about `path` and the options, checked
// before a scene exists (so that `umf generate` fails before generating): the
// format of the extension, Z-up with glTF, and with a rig, the rig file and
// its bone map. Returns the options with the rig read into `rig_data`.
// Throws as export_scene does.
ExportOptions checked_export_options(const std::string& path, ExportOptions options);

// Writes the scene to `path` in the format of its extension and returns the
// files written. BVH holds one skeleton, so a scene of N > 1 agents becomes
// N files "<stem>_<agent name>.bvh" beside `path`. Everything is computed and
// checked before the first byte is written, and every file is written
// atomically, so a failure leaves no partial output.
std::vector<std::string> export_scene(const Scene& scene, const std::string& path, const ExportOptions& options = {});

}  // namespace umf
