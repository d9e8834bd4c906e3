// Internals of the choreography engine shared by its source files: the
// random source, the body description, the controller pose, pose solving
// (two-bone IK, look-at), root motion from planted feet, body paths for
// gaits, and the action timeline that blends actions into one motion.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "umf/core/choreography.h"
#include "umf/retarget/kinematics.h"

namespace umf::choreo {

constexpr float kPi = 3.14159265358979f;

// splitmix64: a small, fast generator whose output is fixed by the standard
// arithmetic alone, so corpora are identical on every platform.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next();
  float uniform(float lo = 0.0f, float hi = 1.0f);
  int integer(int lo, int hi);  // inclusive
  bool chance(float p) { return uniform() < p; }
  template <class T>
  const T& pick(const std::vector<T>& items) { return items[static_cast<size_t>(integer(0, static_cast<int>(items.size()) - 1))]; }

 private:
  uint64_t state_;
};

uint64_t mix_seed(uint64_t a, uint64_t b);

// Smooth 0 -> 1 ramps.
float smoothstep(float x);          // 3x^2 - 2x^3 on [0,1], clamped
float ease_in_out(float x);         // 6x^5 - 15x^4 + 10x^3, zero velocity and acceleration at the ends
// 0 before a, rises to 1 over [a, a+rise], holds, falls to 0 over [b-fall, b].
float envelope(float t, float a, float rise, float b, float fall);

// Lengths and rest landmarks of one skeleton that controllers plan with.
struct Body {
  Skeleton skeleton;
  JointPositions rest;
  float thigh = 0, shin = 0, leg = 0;        // leg = hip to ankle at rest
  float upper_arm = 0, forearm = 0, arm = 0;
  float ankle_height = 0;                    // rest ankle height above the ground
  float pelvis_height = 0;                   // rest pelvis height
  float foot_half_width = 0;                 // |x| of the ankles at rest
  float ankle_z = 0;                         // z of the ankles at rest, relative to the pelvis
  float shoulder_height = 0, shoulder_half_width = 0;
  float stature = 0;                         // head joint height
};
Body make_body(const Skeleton& skeleton);
BodyProportions random_proportions(Rng& rng);

// Limb index 0 is the left limb, 1 the right one.
constexpr int kLeft = 0;
constexpr int kRight = 1;
inline float side_sign(int limb) { return limb == kLeft ? 1.0f : -1.0f; }  // +X is the body's left

struct LegPose {
  glm::vec3 ankle{0.0f};    // ankle target in the heading frame, relative to the ground origin
  float foot_pitch = 0.0f;  // toes down positive, relative to flat on the ground
  float planted = 1.0f;     // 1: the foot bears weight and must not move
  float knee_out = 0.0f;    // knee direction tweak: outward positive
};

struct ArmPose {
  // Gesture target of the wrist relative to the shoulder in the chest frame,
  // x outward from the body (mirrored per side), y up, z forward.
  glm::vec3 wrist{0.05f, -0.5f, 0.02f};
  // Reach target of the wrist in the heading frame relative to the ground
  // origin (not mirrored), used with reach_weight.
  glm::vec3 reach{0.0f};
  float reach_weight = 0.0f;
  glm::vec3 pole{0.2f, 0.0f, -1.0f};  // where the elbow points, chest frame, x outward
};

// Everything a controller decides for one instant. Angles in radians.
// Heading frame: the body's yaw only; +Z forward, +X left, +Y up, origin on
// the ground below the body's reference point.
struct Pose {
  float heading = 0.0f;                   // yaw; positive turns to the left
  glm::vec3 pelvis{0.0f, 0.9f, 0.0f};     // x, z: pelvis shift over the origin; y: pelvis height
  glm::vec3 pelvis_tilt{0.0f};            // pitch (bend forward +), yaw (twist left +), roll (lean right +)
  glm::vec3 spine{0.0f};                  // same convention, spread over spine1..spine3
  glm::vec3 neck{0.0f};                   // pitch (look down +), yaw (look left +), roll
  glm::vec3 collar[2] = {glm::vec3(0.0f), glm::vec3(0.0f)};  // shrug: roll outward-up +
  LegPose leg[2];
  ArmPose arm[2];
  glm::vec3 free_velocity{0.0f};          // heading-frame velocity (m/s) while no foot is planted
};

Pose blend(const Pose& a, const Pose& b, float w);
// Interpolates wrist targets along an arc around the shoulder (direction by
// slerp, length linearly) so a blend never drags the hand through the shoulder.
glm::vec3 arc_mix(const glm::vec3& a, const glm::vec3& b, float w);
glm::quat euler_quat(const glm::vec3& pitch_yaw_roll);
glm::quat yaw_quat(float yaw);

// The neutral standing pose of a body: feet under the hips, arms hanging.
Pose stand_pose(const Body& body);
// Fists up in front of the face, knees slightly bent: the fighting stance.
Pose guard_pose(const Body& body);
// Arm hanging beside the body (chest frame, relative to the shoulder).
glm::vec3 hanging_wrist(const Body& body);
// The same hanging arm for a chest pitched forward by chest_pitch radians
// (pelvis tilt plus spine bend): the wrist target that still points down.
glm::vec3 hanging_wrist(const Body& body, float chest_pitch);

// Two-bone IK: given the chain root position and its parent's global
// rotation, the two rest offsets (root->mid, mid->end), the end target and a
// pole (where the middle joint should point), returns the local rotations of
// the root and middle joints. rest_pole is the pole direction of the rest
// pose in the parent frame, which fixes the twist.
void two_bone_ik(const glm::vec3& root, const glm::quat& parent_global, const glm::vec3& offset_mid,
                 const glm::vec3& offset_end, const glm::vec3& target, const glm::vec3& pole,
                 const glm::vec3& rest_pole, glm::quat& local_root, glm::quat& local_mid);

// Pitch and yaw (neck convention) that turn the head toward a direction given
// in the chest frame.
glm::vec3 look_at_angles(const glm::vec3& direction_in_chest);

// Local rotations and the root position (relative to the ground origin) of a
// pose. foot_yaw holds the yaw of each foot (planted feet keep theirs).
struct SolvedPose {
  JointRotations local;
  glm::vec3 root;
};
SolvedPose solve_pose(const Body& body, const Pose& pose, const float foot_yaw[2]);

// Root motion from planted feet: each frame is posed, then the ground origin
// is moved so that the foot that stayed planted since the last frame keeps its
// world position; with no planted foot the origin moves with free_velocity.
RotationMotion integrate_motion(const Body& body, const std::vector<Pose>& poses, float fps,
                                const glm::vec3& start_origin, float start_heading);

// Path of a body's reference point for a gait: heading-frame velocity and yaw
// rate as functions of time, integrated finely so footholds can be planned.
class BodyPath {
 public:
  BodyPath(std::function<glm::vec3(float)> velocity, std::function<float(float)> yaw_rate, float t0, float t1);
  glm::vec3 position(float t) const;  // world, relative to the path start
  float heading(float t) const;
  // A world point expressed in the heading frame at time t.
  glm::vec3 to_local(const glm::vec3& world, float t) const;
  glm::vec3 to_world(const glm::vec3& local, float t) const;

 private:
  float t0_, dt_;
  std::vector<glm::vec3> positions_;
  std::vector<float> headings_;
};

// Parameters of a cyclic gait (walk, jog, run, crawl, dance steps).
struct GaitParams {
  float period = 1.1f;            // seconds per full cycle (two steps)
  float stance = 0.62f;           // fraction of the cycle a foot is planted
  float step_height = 0.08f;      // ankle lift at mid swing
  float stance_width = 0.0f;      // extra half width of the feet
  float bob = 0.02f;              // pelvis vertical bob amplitude
  float crouch = 0.03f;           // pelvis lowered below rest
  float lean = 0.05f;             // forward torso lean
  float arm_swing = 0.25f;        // wrist swing amplitude (m)
  float elbow_bend = 0.0f;        // 0 straight arms, 1 arms bent at 90 degrees
  float phase_offset = 0.0f;      // phase of the left foot at t = 0
  bool crawl = false;             // hands and knees
};
// A gait controller over a body path; the returned function gives the pose
// at time t. activity (0..1) scales step height, bob and lean so a gait can
// start from and settle into a standing pose; the path's velocity should be
// scaled by the same envelope.
std::function<Pose(float)> gait_controller(const Body& body, const GaitParams& gait,
                                           std::shared_ptr<const BodyPath> path,
                                           std::function<float(float)> activity);

// One action of a timeline.
struct Action {
  std::string name;               // one of single_action_names() or an interaction part
  std::string side;               // "left", "right", "both" or ""
  float duration = 1.0f;
  std::function<Pose(float)> pose;  // t in [0, duration]; clamps or continues outside
  std::vector<std::string> phrases;  // verb phrases: "walks forward slowly"
};

// Actions one after another, each blended into the next over blend seconds;
// each action's heading is relative to where the previous one ended.
struct Timeline {
  std::vector<Action> actions;
  float blend = 0.5f;
  float duration() const;
};
std::vector<Pose> sample_timeline(const Timeline& timeline, float fps, int frames);
int frame_count(float seconds, float fps);

// Single-person action library (single_actions.cpp).
Action make_single_action(const std::string& name, const Body& body, Rng& rng, const std::string& side = "");
// Builders shared with pair and group scenes.
Action make_idle(const Body& body, Rng& rng, float duration);
Action make_walk(const Body& body, Rng& rng, float speed, float duration, float yaw_rate = 0.0f,
                 float direction = 0.0f, const std::string& name = "walk");
Action make_wave(const Body& body, Rng& rng, int limb_mask, float duration);
Action make_bow(const Body& body, Rng& rng, float duration, float depth);
Action make_dance(const Body& body, Rng& rng, float duration);

// Captions (captions.cpp).
std::vector<std::string> sequence_captions(const std::vector<Action>& actions, Rng& rng, int count);
std::vector<std::string> scene_captions(const std::vector<std::string>& phrasings, Rng& rng, int count);

// Moves and turns a whole motion in the ground plane (root and pelvis orientation).
void place_motion(RotationMotion& motion, float yaw, const glm::vec3& translation);

}  // namespace umf::choreo
