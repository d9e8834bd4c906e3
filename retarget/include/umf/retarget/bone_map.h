// Which bone of a character rig plays which SMPL-22 joint: name presets for
// the common rigs, auto-detection, and user maps in JSON.
//
//   std::string preset;
//   BoneMap map = detect_bone_map(rig, &preset, "character.fbx");   // "mixamo", ..., "topology"
//   BoneMap mine = bone_map_from_json("my_map.json");               // {"pelvis": "Hips", ...}
//
// A joint's bone is the one whose origin sits at the joint and whose rotation
// turns the next bone down the chain: left_hip -> the thigh, left_knee -> the
// shin, left_ankle -> the foot, left_foot -> the toes, left_collar -> the
// clavicle, left_shoulder -> the upper arm, left_elbow -> the forearm,
// left_wrist -> the hand, pelvis -> the hips.
//
// Names are matched tolerantly: case-insensitively, ignoring a namespace
// prefix up to the last ':' or '|' ("mixamorig:", "Armature|"), ignoring the
// separators . _ - and space, and reading the words Left/Right as L/R, so
// "thigh.L", "Thigh_l", "LeftThigh" and "L Thigh" meet their preset entries.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "umf/retarget/rig.h"
#include "umf/retarget/skeleton.h"

namespace umf {

struct BoneMap {
  std::array<std::string, kNumJoints> bones;  // rig bone per SMPL joint, "" = unmapped

  bool mapped(int joint) const { return !bones[joint].empty(); }
  int mapped_count() const;
};

// "mixamo", "rigify", "unreal", "cmu", "smpl".
const std::vector<std::string>& bone_map_preset_names();
// A preset with its canonical names (the first spelling of each joint).
// Throws InvalidArgument naming the known presets for an unknown name.
BoneMap bone_map_preset(const std::string& name);
// A preset matched against a rig: the rig's own spelling of every joint the
// preset knows and the rig has. Throws InvalidArgument for an unknown name.
BoneMap match_bone_map_preset(const Rig& rig, const std::string& name);

// Tries every preset on the rig's names and takes the one matching the most
// joints (hips and both legs required); when none does, finds the joints from
// the rest pose's topology: two chains hanging down from the pelvis (legs),
// one rising (spine, neck, head), two reaching sideways from the spine's upper
// part (arms), the two longest consecutive segments of a limb being
// thigh+shin or upper arm+forearm. *preset_name gets the preset's name or
// "topology". Throws DataError(source, ...) naming the missing joints when
// neither finds a pelvis with two legs.
BoneMap detect_bone_map(const Rig& rig, std::string* preset_name = nullptr, const std::string& source = "rig");

// User maps: a JSON object from SMPL joint names (pelvis, left_hip, ... as in
// smpl_joint_names) to rig bone names. Unknown joint names, non-string values
// and a bone used for two joints throw DataError(source or path, ...).
BoneMap bone_map_from_json(const std::string& path);
BoneMap bone_map_from_json(const nlohmann::json& json, const std::string& source);
nlohmann::json bone_map_to_json(const BoneMap& map);

// Index of a rig bone by name: the exact name first, else the single bone
// whose tolerant form (see above) equals the name's; -1 when there is none.
int find_bone(const Rig& rig, const std::string& name);
// The tolerant form of a bone name: "mixamorig:LeftUpLeg" -> "lupleg".
std::string canonical_bone_name(const std::string& name);

}  // namespace umf
