// The export flags `umf generate` and `umf export` share.
#pragma once

#include <memory>

#include <CLI/CLI.hpp>

#include "umf/retarget/export.h"

namespace umf::cli {

inline void add_export_flags(CLI::App* cmd, ExportOptions& o) {
  cmd->add_option("--rig", o.rig, "Retarget onto this rig (.bvh, .fbx, .gltf, .glb, .dae or rig .json)");
  cmd->add_option("--map", o.bone_map, "Bone map with --rig: auto, a preset (mixamo, rigify, unreal, cmu, smpl) or a .json map")
      ->capture_default_str();
  cmd->add_flag("--in-place", o.in_place, "Remove horizontal root motion");
  cmd->add_flag("!--no-foot-lock", o.lock_feet,
                "Do not plant the feet during contacts (scenes from generate are solved and planted already: "
                "generate them with --no-solve to keep raw feet)");
  cmd->add_flag("--z-up", o.z_up, "BVH/FBX: turn the world so that Z is up");
  cmd->add_flag("--bvh-cm", o.bvh_centimetres, "BVH: write centimetres instead of metres");
}

}  // namespace umf::cli
