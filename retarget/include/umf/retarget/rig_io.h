// Reading character rigs: BVH, FBX, glTF/GLB and Collada through Assimp, and
// the project's rig JSON (what the Blender add-on hands over).
//
//   RigReadReport report;
//   Rig rig = read_rig("character.fbx", &report);   // metres, Y up, rest pose of the file
//   nlohmann::json j = rig_to_json(rig);             // and back: rig_from_json(j, "where")
//
// The rig is the file's node hierarchy: for skinned files the skeleton of the
// skin's bones (their common ancestor and everything below it), otherwise the
// node tree below the scene root. Container nodes above the skeleton that have
// a single child (Assimp's RootNode, an FBX armature object) are collapsed into
// the first bone, Assimp's FBX pivot helpers ($AssimpFbx$) into their
// children, and mesh, camera and light leaves are dropped. Node scale is baked
// into the rest translations (a Rig has no scale).
//
// Units and axes: FBX from its UnitScaleFactor (centimetres per unit) and its
// Up/Front/Coord axis metadata; glTF is metres and Y up by definition; Collada
// units and up axis are applied by Assimp itself; BVH has neither, so its unit
// is the candidate (metres, centimetres, inches, CMU's 0.056444 m) that makes
// the rest pose closest to 1.7 m tall — a human-sized rig is assumed — and Z is
// taken as up only when the rest pose is 1.5x taller along Z than along Y.
//
// Errors: a missing, unreadable or unsupported file, a scene without skeleton
// nodes, duplicate bone names or a cyclic hierarchy (JSON) throw DataError
// naming the file and the problem.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "umf/retarget/rig.h"

namespace umf {

// What read_rig decided, for logs and tests.
struct RigReadReport {
  std::string format;            // "bvh", "fbx", "gltf", "dae", "json"
  float metres_per_unit = 1.0f;  // applied to the file's coordinates
  std::string unit_source;       // "FBX UnitScaleFactor", "BVH height heuristic", ...
  std::string up_axis;           // the file's up axis, e.g. "+Y", "+Z"
  int dropped_nodes = 0;         // container, helper, mesh, camera and light nodes left out
};

// Reads a rig from .bvh, .fbx, .gltf, .glb, .dae or .json (rig JSON).
Rig read_rig(const std::string& path, RigReadReport* report = nullptr);

// Rig JSON: {"format": "umf-rig", "version": 1, "units": "metres", "up": "+Y",
// "bones": [{"name": "spine", "parent": null, "translation": [x, y, z],
// "rotation": [w, x, y, z]}, ...]}. A parent is a bone name, a bone index or
// null for the root; bones may come in any order (they are sorted parents
// first). Translations and rotations are the rest pose in the parent's frame.
Rig rig_from_json(const nlohmann::json& json, const std::string& source);
nlohmann::json rig_to_json(const Rig& rig);

}  // namespace umf
