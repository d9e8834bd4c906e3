// Foot locking: during foot contacts the ankle and foot joints stay planted,
// by analytic two-bone leg IK on a solved RotationMotion, faded in before and
// out after each contact so nothing pops. Only rotations change, so bone
// lengths stay exactly the skeleton's.
//
// Contacts are rows {l_ankle, l_foot, r_ankle, r_foot}, as in AgentMotion and
// the 262-d features. Row t in contact means the joint stays put from frame t
// to frame t + 1 (the InterHuman rule), so a contact run of rows s..e holds
// the joint still over frames s..e+1.
//
// Basic usage:
//   umf::RotationMotion m = umf::solve_rotations(agent.joints, skeleton);
//   umf::lock_feet(m, agent.contacts);   // empty contacts: detected from m
#pragma once

#include <array>
#include <vector>

#include "umf/retarget/kinematics.h"

namespace umf {

// The InterHuman contact rule (the same as core's FootContactRule): a foot
// joint is in contact when its squared per-frame displacement is below
// velocity_squared (m^2) and its height above the floor below the joint's limit.
struct ContactThresholds {
  float velocity_squared = 0.001f;
  float ankle_height = 0.12f;
  float foot_height = 0.05f;
};

// One row per frame (T rows; the last frame repeats the row before it, having
// no velocity of its own), 1 for contact.
std::vector<std::array<float, 4>> detect_foot_contacts(const JointMotion& motion, const ContactThresholds& rule = {},
                                                       float floor_height = 0.0f);

struct FootLockOptions {
  float contact_threshold = 0.5f;  // a contact value at or above it is a contact
  int blend_frames = 4;            // frames over which a lock fades in before and out after a contact
  int merge_gap_frames = 2;        // contact runs this close together are one plant
  float floor_height = 0.0f;       // planted joints are kept on or above it (Y up)
  // Fraction of the leg's length over which the ankle eases into full
  // extension instead of snapping the knee straight; 0 for a hard limit.
  float soft_reach = 0.02f;
  // A model can mark a foot in contact while the whole body glides (its
  // decoder loses the steps). Pinning such a foot would drag the leg out
  // straight, so a contact run whose joint strays farther than this from the
  // run's mean (horizontally, metres) is left as it is. Real plants stay
  // within it: the corpus's pivots and shuffles spread up to about 0.16 m.
  float max_plant_spread = 0.3f;
  // Nor is a contact row whose joint is higher above the floor than the
  // contact rule's limit (detection.ankle_height or foot_height) plus this
  // margin: a model that marks a kicking foot as planted would lose the kick.
  float max_plant_height_margin = 0.03f;
  ContactThresholds detection;     // for contacts detected from the motion
};

// Plants each foot joint at the mean position of its contact run (raised to
// the floor if below it); gliding or raised contacts are skipped (see
// FootLockOptions). The knee keeps its bend plane; the ankle keeps its
// orientation except for the turn that puts the foot joint on its target.
// `contacts` has T or T - 1 rows (features give T - 1), or none: then they are
// detected from the motion with options.detection. Targets out of the leg's
// reach are approached as far as the leg goes. Throws InvalidArgument for
// contacts of another length, non-finite contact values, mismatched motion
// arrays or bad options.
void lock_feet(RotationMotion& motion, const std::vector<std::array<float, 4>>& contacts,
               const FootLockOptions& options = {});

// Raises the root wherever a joint is below the floor (Y up), by the depth of
// the deepest joint eased in and out over `ease_seconds` on either side, so
// that no joint stays below the floor and nothing pops. A skeleton of median
// bone lengths solved onto a model's joints can have longer legs than the
// model gave it in some frames; this keeps those feet out of the floor.
// Frames farther than ease_seconds from any such frame are unchanged. Throws
// InvalidArgument for a non-finite floor, a negative ease or fps <= 0.
void lift_above_floor(RotationMotion& motion, float floor_height = 0.0f, float ease_seconds = 0.3f);

}  // namespace umf
