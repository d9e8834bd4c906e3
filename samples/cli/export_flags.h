// The export flags `umf generate` and `umf export` share.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "umf/error.h"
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

// Refuses export flags that would do nothing for this output, rather than
// ignore them without a word; then checks the rest as the export will
// (checked_export_options), before any work.
inline ExportOptions checked_export_flags(const std::string& out, const ExportOptions& o) {
  const ExportFormat format = export_format_for(out);
  std::vector<std::string> idle;
  if (format == ExportFormat::kJson) {
    if (!o.rig.empty()) idle.push_back("--rig");
    if (o.bone_map != "auto") idle.push_back("--map");
    if (o.in_place) idle.push_back("--in-place");
    if (o.z_up) idle.push_back("--z-up");
  } else if (o.rig.empty() && o.bone_map != "auto") {
    throw InvalidArgument("--map applies with --rig only");
  }
  if (o.bvh_centimetres && format != ExportFormat::kBvh) idle.push_back("--bvh-cm");
  if (!idle.empty()) {
    std::string names;
    for (const auto& flag : idle) names += (names.empty() ? "" : ", ") + flag;
    const std::string why = format == ExportFormat::kJson ? "a .json scene keeps the generated joints, unexported"
                                                          : "it is for .bvh";
    throw InvalidArgument(names + (idle.size() == 1 ? " does" : " do") + " nothing for '" + out + "': " + why);
  }
  return checked_export_options(out, o);
}

}  // namespace umf::cli
