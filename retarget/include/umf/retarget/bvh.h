// BVH motion capture: reading any BVH skeleton through Assimp, mapping it
// onto the SMPL-22 joints by name, and writing SMPL-22 motions as BVH (Assimp
// reads BVH but cannot write it).
//
// Basic usage:
//   BvhClip clip = read_bvh("01_01.bvh");          // file units and axes
//   BvhMapReport report;
//   JointMotion m = map_to_smpl22(clip, {}, &report);  // Y-up metres, floor at 0
//   RotationMotion r = rotations_from_positions(m, estimate_skeleton(m));
//   write_bvh("out.bvh", r);
//
// Errors: every unreadable or malformed file throws DataError naming the file
// and the problem (bad channel counts, truncated frames, unmappable joints).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "umf/retarget/kinematics.h"

namespace umf {

struct RigAnimation;

// One node of a BVH hierarchy: a JOINT/ROOT, or an End Site (named
// "EndSite_<parent>", no channels).
struct BvhJoint {
  std::string name;
  int parent = -1;                    // index into BvhClip::joints, -1 for the root
  glm::vec3 offset{0.0f};             // rest offset from the parent, file units
  std::vector<std::string> channels;  // e.g. "Xposition", "Zrotation"
  bool end_site = false;
};

// A BVH clip as stored: the file's own skeleton, units and axes.
struct BvhClip {
  std::string path;
  float fps = 0.0f;                              // 1 / Frame Time
  std::vector<BvhJoint> joints;                  // file order, parents first
  std::vector<std::vector<glm::vec3>> positions; // [frame][joint] global positions, file units
  int num_frames() const { return static_cast<int>(positions.size()); }
  // Index of the joint with exactly this name, -1 if none.
  int find(const std::string& name) const;
};

// Reads a BVH file. The hierarchy and MOTION section are validated first
// (channel names and counts, "Frames:" against the value lines, values per
// line against the channel total), then Assimp imports the animation and the
// global positions are composed from its per-node keys.
BvhClip read_bvh(const std::string& path);

struct BvhMapOptions {
  bool floor_at_zero = true;    // shift so the feet stand on y = 0
  float metres_per_unit = 0.0f; // 0: detect from the standing height
};

// What map_to_smpl22 decided, for logs and tests.
struct BvhMapReport {
  std::string unit;                             // "metres", "centimetres", "inches", "CMU units", "given"
  float metres_per_unit = 1.0f;
  std::string up_axis;                          // "+Y", "+Z", ...
  // Rest-pose height from the lowest foot joint to the top of the head: the
  // Head joint's End Site when present, else the head joint plus 0.10 m.
  float standing_height = 0.0f;                 // metres
  float floor_shift = 0.0f;                     // metres subtracted from y
  std::array<std::string, kNumJoints> sources;  // source joint per SMPL joint ("" = interpolated)
};

// Maps a clip onto the 22 SMPL joints by name. Understood: the project's own
// SMPL names; CMU names (Hips, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase,
// LowerBack, Spine, Spine1, Neck, Neck1, Head, LeftShoulder = collar, LeftArm,
// LeftForeArm, LeftHand); Boxing/MotionBuilder names (Hips, Ab, Chest, Neck,
// Head, LeftCollar, LeftShoulder = upper arm, LeftElbow, LeftWrist, LeftHip,
// LeftKnee, LeftAnkle, LeftToes); common Mixamo-style variants ("mixamorig:"
// prefixes, UpperArm, Thigh, Clavicle, ...). "LeftShoulder" is a collar when
// an upper-arm joint hangs below it and an upper arm when a collar is its
// parent. spine1..3 are placed along the source's pelvis-to-neck chain at the
// SMPL reference body's length fractions; a missing or degenerate collar is
// placed 40% of the way from the neck base to the shoulder. The result is
// Y-up, metres, at the clip's frame rate. Throws DataError naming the file
// and the required joints it could not find.
JointMotion map_to_smpl22(const BvhClip& clip, const BvhMapOptions& options = {}, BvhMapReport* report = nullptr);

enum class BvhUnits { kMetres, kCentimetres };

enum class BvhUpAxis { kY, kZ };

struct BvhWriteOptions {
  BvhUnits units = BvhUnits::kMetres;
  BvhUpAxis up = BvhUpAxis::kY;  // kZ: the motion turned +90 degrees about X
};

// Writes an SMPL-22 motion as BVH, atomically. Joint names are SMPL's
// (pelvis, left_hip, ...); OFFSETs are the skeleton's rest offsets, so each
// joint's channels are exactly the motion's local rotation of that joint (a
// joint's rotation turns the offsets of its children, in both conventions).
// The root has 6 channels "Xposition Yposition Zposition Zrotation Yrotation
// Xrotation" holding the absolute pelvis position; other joints have
// "Zrotation Yrotation Xrotation": R = Rz * Ry * Rx, angles in degrees.
// Frame Time = 1 / fps. Leaves get an End Site.
void write_bvh(const std::string& path, const RotationMotion& motion, const BvhWriteOptions& options = {});
// Any rig: OFFSETs are the rest translations and the channels the local
// rotations (BVH has no rest rotation; its transform form is the rig's, so
// world poses are identical). Names have white space replaced by '_'.
// Throws DataError (validate_animation) for bad input.
void write_bvh(const std::string& path, const RigAnimation& motion, const BvhWriteOptions& options = {});

}  // namespace umf
