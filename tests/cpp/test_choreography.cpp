// The procedural choreography engine: every action generates, motion is
// physically valid (bone lengths, foot plants, ground), actions do what their
// captions say, scenes keep bodies apart, the corpus is reproducible.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "umf/core/choreography.h"
#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/npy.h"
#include "umf/core/physics_check.h"

namespace fs = std::filesystem;

namespace umf {
namespace {

ClipPhysics physics(const std::vector<RotationMotion>& people) {
  MotionClip clip;
  clip.fps = people[0].fps;
  for (const auto& m : people) clip.people.push_back(features_from_rotations(m));
  return measure_clip_physics(clip);
}

double slide_per_contact_frame(const ClipPhysics& p) {
  return p.contact_frames > 0 ? p.foot_slide_sum_m / p.contact_frames : 0.0;
}

// Largest deviation of any bone from its skeleton length over the motion.
double bone_drift(const RotationMotion& m) {
  JointMotion joints = forward_kinematics(m);
  double worst = 0.0;
  for (const auto& f : joints.frames)
    for (int j = 1; j < kNumJoints; ++j)
      worst = std::max(worst, std::abs(static_cast<double>(glm::length(f[j] - f[smpl_parents()[j]])) -
                                       m.skeleton.bone_length(j)));
  return worst;
}

glm::vec3 facing_at(const JointMotion& m, int t) { return facing_direction(m.frames[t]); }

bool mentions(const std::vector<std::string>& captions, const std::string& word) {
  for (const auto& c : captions)
    if (c.find(word) != std::string::npos) return true;
  return false;
}

const SingleClip& clip_of(const std::string& action, uint64_t seed = 11) {
  static std::map<std::pair<std::string, uint64_t>, SingleClip> cache;
  auto key = std::make_pair(action, seed);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, generate_single_clip(seed, 20.0f, action)).first;
  return it->second;
}

TEST(Choreography, EverySingleActionIsPhysicallyValid) {
  double slide_sum = 0.0;
  long contacts = 0;
  for (const auto& action : single_action_names()) {
    for (uint64_t seed : {1u, 2u, 3u}) {
      const SingleClip& clip = clip_of(action, seed);
      SCOPED_TRACE(action + " seed " + std::to_string(seed));
      ASSERT_EQ(clip.segments.size(), 1u);
      EXPECT_EQ(clip.segments[0].action, action);
      ASSERT_GE(clip.captions.size(), 3u);
      float seconds = clip.motion.num_frames() / clip.motion.fps;
      EXPECT_GE(seconds, 1.95f);
      EXPECT_LE(seconds, 10.05f);
      EXPECT_LT(bone_drift(clip.motion), 1e-4);
      ClipPhysics p = physics({clip.motion});
      EXPECT_LT(p.ground_penetration_m, 0.02);
      // Standing on the ground: the lowest joint touches it at some point.
      JointMotion joints = forward_kinematics(clip.motion);
      float lowest = 1e9f;
      for (const auto& f : joints.frames)
        for (const auto& q : f) lowest = std::min(lowest, q.y);
      EXPECT_LT(lowest, 0.04f);
      EXPECT_LT(slide_per_contact_frame(p), 0.01) << "contact frames " << p.contact_frames;
      slide_sum += p.foot_slide_sum_m;
      contacts += p.contact_frames;
      if (seed == 1)
        std::printf("%-20s frames %4d  contact %4d  slide %.2f cm/frame  penetration %.2f cm\n", action.c_str(),
                    p.frames, p.contact_frames, 100.0 * slide_per_contact_frame(p), 100.0 * p.ground_penetration_m);
    }
  }
  ASSERT_GT(contacts, 0);
  EXPECT_LT(slide_sum / contacts, 0.005);
}

TEST(Choreography, RandomSequencesAreValidAndCaptioned) {
  double slide_sum = 0.0;
  long contacts = 0;
  for (uint64_t seed = 100; seed < 140; ++seed) {
    SingleClip clip = generate_single_clip(seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    ASSERT_FALSE(clip.segments.empty());
    ASSERT_LE(clip.segments.size(), 3u);
    ASSERT_GE(clip.captions.size(), 3u);
    float seconds = clip.motion.num_frames() / clip.motion.fps;
    EXPECT_GE(seconds, 1.95f);
    EXPECT_LE(seconds, 10.05f);
    ClipPhysics p = physics({clip.motion});
    EXPECT_LT(p.ground_penetration_m, 0.02);
    slide_sum += p.foot_slide_sum_m;
    contacts += p.contact_frames;
    for (const auto& c : clip.captions) EXPECT_EQ(c.back(), '.');
    if (clip.segments.size() > 1)
      for (const auto& c : clip.captions)
        EXPECT_TRUE(c.find("then") != std::string::npos || c.find(", ") != std::string::npos) << c;
  }
  EXPECT_LT(slide_sum / contacts, 0.01);
}

TEST(Choreography, WalkingMovesForwardAndBackwardsMovesBack) {
  for (const std::string action : {"walk", "jog", "run", "walk backwards"}) {
    const SingleClip& clip = clip_of(action);
    JointMotion joints = forward_kinematics(clip.motion);
    glm::vec3 face = facing_at(joints, 0);
    glm::vec3 travel = joints.frames.back()[kPelvis] - joints.frames.front()[kPelvis];
    float along = glm::dot(travel, face);
    if (action == "walk backwards") {
      EXPECT_LT(along, -0.5f) << action;
    } else {
      EXPECT_GT(along, 1.0f) << action;
    }
  }
}

TEST(Choreography, TurnChangesFacingAndSidestepMovesSideways) {
  const SingleClip& turn = clip_of("turn");
  JointMotion joints = forward_kinematics(turn.motion);
  glm::vec3 a = facing_at(joints, 0), b = facing_at(joints, joints.num_frames() - 1);
  float angle = std::atan2(glm::cross(a, b).y, glm::dot(a, b));
  // Positive yaw is a turn to the left (+Z towards +X).
  if (turn.segments[0].side == "left") {
    EXPECT_GT(angle, 1.2f);
  } else {
    EXPECT_LT(angle, -1.2f);
  }
  EXPECT_TRUE(mentions(turn.captions, turn.segments[0].side) || mentions(turn.captions, "around"));

  const SingleClip& side = clip_of("sidestep");
  JointMotion s = forward_kinematics(side.motion);
  glm::vec3 travel = s.frames.back()[kPelvis] - s.frames.front()[kPelvis];
  float left = glm::dot(travel, glm::cross(glm::vec3(0, 1, 0), facing_at(s, 0)));
  if (side.segments[0].side == "left") {
    EXPECT_GT(left, 0.3f);
  } else {
    EXPECT_LT(left, -0.3f);
  }
  EXPECT_TRUE(mentions(side.captions, "to the " + side.segments[0].side));
}

TEST(Choreography, JumpLiftsThePelvisAndSitLowersIt) {
  for (const std::string action : {"jump in place", "jump forward"}) {
    JointMotion j = forward_kinematics(clip_of(action).motion);
    float start = j.frames[0][kPelvis].y, top = start, low_foot = 1e9f;
    for (const auto& f : j.frames) top = std::max(top, f[kPelvis].y);
    for (const auto& f : j.frames) low_foot = std::min(low_foot, std::max(f[kLeftFoot].y, f[kRightFoot].y));
    EXPECT_GT(top - start, 0.1f) << action;
    // Both feet leave the ground at the top of the jump.
    float both_up = 0.0f;
    for (const auto& f : j.frames) both_up = std::max(both_up, std::min(f[kLeftFoot].y, f[kRightFoot].y));
    EXPECT_GT(both_up, 0.1f) << action;
  }
  for (const std::string action : {"sit down", "lie down", "squat", "kneel"}) {
    JointMotion j = forward_kinematics(clip_of(action).motion);
    float start = j.frames[0][kPelvis].y, low = start;
    for (const auto& f : j.frames) low = std::min(low, f[kPelvis].y);
    float limit = action == "sit down" || action == "lie down" ? 0.25f : 0.75f;
    EXPECT_LT(low, limit * start) << action;
  }
}

TEST(Choreography, NamedLimbDoesTheAction) {
  for (const std::string side : {"left", "right"}) {
    for (uint64_t seed = 1; seed < 40; ++seed) {
      const SingleClip& wave = clip_of("wave", seed);
      if (wave.segments[0].side != side) continue;
      JointMotion j = forward_kinematics(wave.motion);
      int wrist = side == "left" ? kLeftWrist : kRightWrist, shoulder = side == "left" ? kLeftShoulder : kRightShoulder;
      int other = side == "left" ? kRightWrist : kLeftWrist, other_shoulder = side == "left" ? kRightShoulder : kLeftShoulder;
      int above = 0, other_above = 0;
      for (const auto& f : j.frames) {
        above += f[wrist].y > f[shoulder].y;
        other_above += f[other].y > f[other_shoulder].y;
      }
      EXPECT_GT(above, j.num_frames() / 3) << side;
      EXPECT_EQ(other_above, 0) << side;
      EXPECT_TRUE(mentions(wave.captions, side + " hand") || mentions(wave.captions, side + " arm"));
      break;
    }
    for (uint64_t seed = 1; seed < 40; ++seed) {
      const SingleClip& kick = clip_of("kick", seed);
      if (kick.segments[0].side != side) continue;
      JointMotion j = forward_kinematics(kick.motion);
      int foot = side == "left" ? kLeftAnkle : kRightAnkle, other = side == "left" ? kRightAnkle : kLeftAnkle;
      float lift = 0.0f, other_lift = 0.0f;
      for (const auto& f : j.frames) {
        lift = std::max(lift, f[foot].y);
        other_lift = std::max(other_lift, f[other].y);
      }
      EXPECT_GT(lift, 0.3f) << side;
      EXPECT_LT(other_lift, 0.15f) << side;
      EXPECT_TRUE(mentions(kick.captions, side + " leg") || mentions(kick.captions, side + " foot"));
      break;
    }
  }
}


// Interior angle at b of the segment chain a-b-c (pi for a straight limb).
float joint_angle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  glm::vec3 u = glm::normalize(a - b), v = glm::normalize(c - b);
  return std::acos(std::clamp(glm::dot(u, v), -1.0f, 1.0f));
}

constexpr float kDegree = 3.14159265f / 180.0f;

TEST(Choreography, BowingArmsHangDownInsteadOfTurningWithTheChest) {
  int checked = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const SingleClip& clip = clip_of("bow", seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    JointMotion j = forward_kinematics(clip.motion);
    // The deepest moment of the bow: the head furthest below its start.
    int deepest = 0;
    for (int t = 0; t < j.num_frames(); ++t)
      if (j.frames[t][kHead].y < j.frames[deepest][kHead].y) deepest = t;
    const auto& f = j.frames[deepest];
    ASSERT_LT(f[kHead].y, j.frames[0][kHead].y - 0.05f) << "no visible bow";
    const float arm = clip.motion.skeleton.bone_length(kLeftElbow) + clip.motion.skeleton.bone_length(kLeftWrist);
    const glm::vec3 forward = facing_direction(j.frames[0]);
    for (int i = 0; i < 2; ++i) {
      if (i == 1 && clip.segments[0].side == "right") continue;  // that hand rests on the chest
      int shoulder = i ? kRightShoulder : kLeftShoulder, wrist = i ? kRightWrist : kLeftWrist;
      glm::vec3 d = f[wrist] - f[shoulder];
      // Hanging: well below the shoulder and not swung back behind the body.
      EXPECT_LT(d.y, -0.8f * arm) << "wrist " << i;
      EXPECT_GT(glm::dot(d, forward), -0.1f) << "wrist " << i;
      ++checked;
    }
  }
  EXPECT_GE(checked, 12);
}

TEST(Choreography, KickStraightensTheKickingLeg) {
  int checked = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const SingleClip& clip = clip_of("kick", seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    JointMotion j = forward_kinematics(clip.motion);
    const bool left = clip.segments[0].side == "left";
    const int hip = left ? kLeftHip : kRightHip, knee = left ? kLeftKnee : kRightKnee, ankle = left ? kLeftAnkle : kRightAnkle;
    const glm::vec3 forward = facing_direction(j.frames[0]);
    float straightest = 0.0f, reach = 0.0f;
    for (const auto& f : j.frames) {
      if (f[ankle].y < 0.3f) continue;  // only while the foot is up
      straightest = std::max(straightest, joint_angle(f[hip], f[knee], f[ankle]));
      reach = std::max(reach, glm::dot(f[ankle] - f[hip], forward));
    }
    // A front kick extends the leg forward, not only lifts the knee.
    EXPECT_GT(straightest, 155.0f * kDegree);
    EXPECT_GT(reach, 0.6f * (clip.motion.skeleton.bone_length(kLeftKnee) + clip.motion.skeleton.bone_length(kLeftAnkle)));
    ++checked;
  }
  EXPECT_EQ(checked, 8);
}

TEST(Choreography, LyingDownStretchesTheLegs) {
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    const SingleClip& clip = clip_of("lie down", seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    JointMotion j = forward_kinematics(clip.motion);
    const auto& f = j.frames.back();
    ASSERT_LT(f[kPelvis].y, 0.25f);
    for (int i = 0; i < 2; ++i) {
      int hip = i ? kRightHip : kLeftHip, knee = i ? kRightKnee : kLeftKnee, ankle = i ? kRightAnkle : kLeftAnkle;
      EXPECT_GT(joint_angle(f[hip], f[knee], f[ankle]), 155.0f * kDegree) << "leg " << i;
      EXPECT_LT(f[knee].y, 0.3f) << "knee raised, leg " << i;
      EXPECT_LT(f[ankle].y, 0.15f) << "leg " << i;
    }
  }
}

TEST(Choreography, SameSeedSameClip) {
  SingleClip a = generate_single_clip(77), b = generate_single_clip(77), c = generate_single_clip(78);
  ASSERT_EQ(a.motion.num_frames(), b.motion.num_frames());
  EXPECT_EQ(a.captions, b.captions);
  for (int t = 0; t < a.motion.num_frames(); ++t) {
    ASSERT_EQ(a.motion.root_positions[t], b.motion.root_positions[t]);
    for (int j = 0; j < kNumJoints; ++j) ASSERT_EQ(a.motion.rotations[t][j], b.motion.rotations[t][j]);
  }
  EXPECT_TRUE(a.captions != c.captions || a.motion.num_frames() != c.motion.num_frames() ||
              a.motion.root_positions.back() != c.motion.root_positions.back());
  EXPECT_NE(clip_seed(1, 0, 5), clip_seed(1, 1, 5));
  EXPECT_NE(clip_seed(1, 0, 5), clip_seed(2, 0, 5));
  EXPECT_THROW(generate_single_clip(1, 20.0f, "levitate"), InvalidArgument);
}

float min_pelvis_distance(const JointMotion& a, const JointMotion& b) {
  float d = 1e9f;
  for (int t = 0; t < a.num_frames(); ++t) {
    glm::vec3 u = a.frames[t][kPelvis] - b.frames[t][kPelvis];
    d = std::min(d, std::sqrt(u.x * u.x + u.z * u.z));
  }
  return d;
}

TEST(Choreography, EveryPairInteractionIsValidAndKeepsBodiesApart) {
  for (const auto& kind : pair_interaction_names()) {
    for (uint64_t seed : {1u, 2u}) {
      SCOPED_TRACE(kind + " seed " + std::to_string(seed));
      PairScene scene = generate_pair_scene(seed, 30.0f, kind);
      EXPECT_EQ(scene.interaction, kind);
      ASSERT_EQ(scene.people.size(), 2u);
      ASSERT_EQ(scene.people[0].num_frames(), scene.people[1].num_frames());
      ASSERT_GE(scene.captions.size(), 3u);
      EXPECT_LT(bone_drift(scene.people[0]), 1e-4);
      ClipPhysics p = physics(scene.people);
      EXPECT_LT(p.ground_penetration_m, 0.02);
      EXPECT_LT(slide_per_contact_frame(p), 0.01);
      JointMotion a = forward_kinematics(scene.people[0]), b = forward_kinematics(scene.people[1]);
      float apart = min_pelvis_distance(a, b);
      EXPECT_GT(apart, kind == "hug" ? 0.25f : 0.35f);
      if (seed == 1)
        std::printf("%-26s frames %4d  slide %.2f cm/frame  pelvis distance >= %.2f m  overlap max %.1f cm\n", kind.c_str(),
                    p.frames, 100.0 * slide_per_contact_frame(p), apart, 100.0 * p.interpenetration_max_m);
    }
  }
}

TEST(Choreography, ShakeHandsBringsRightHandsTogether) {
  for (uint64_t seed = 1; seed < 6; ++seed) {
    PairScene scene = generate_pair_scene(seed, 30.0f, "shake hands");
    JointMotion a = forward_kinematics(scene.people[0]), b = forward_kinematics(scene.people[1]);
    float closest = 1e9f, left_closest = 1e9f;
    for (int t = 0; t < a.num_frames(); ++t) {
      closest = std::min(closest, glm::length(a.frames[t][kRightWrist] - b.frames[t][kRightWrist]));
      left_closest = std::min(left_closest, glm::length(a.frames[t][kLeftWrist] - b.frames[t][kLeftWrist]));
    }
    EXPECT_LT(closest, 0.10f) << "seed " << seed;
    EXPECT_GT(left_closest, 0.25f) << "seed " << seed;
    EXPECT_TRUE(mentions(scene.captions, "shake"));
  }
}


TEST(Choreography, HelpUpJoinsTheHandsBeforePulling) {
  for (uint64_t seed = 1; seed < 16; ++seed) {
    PairScene scene = generate_pair_scene(seed, 30.0f, "help up");
    SCOPED_TRACE("seed " + std::to_string(seed));
    JointMotion a = forward_kinematics(scene.people[0]), b = forward_kinematics(scene.people[1]);
    // Frames in which the seated person is still low, before being pulled up.
    float closest = 1e9f;
    int seated = 0;
    for (int t = 0; t < a.num_frames(); ++t) {
      if (b.frames[t][kPelvis].y > 0.3f) continue;
      ++seated;
      closest = std::min(closest, glm::length(a.frames[t][kRightWrist] - b.frames[t][kRightWrist]));
    }
    ASSERT_GT(seated, 30);
    EXPECT_LT(closest, 0.12f);
  }
}

TEST(Choreography, SideBySideAndFollowingKeepTheirFormation) {
  PairScene side = generate_pair_scene(3, 30.0f, "walk side by side");
  JointMotion a = forward_kinematics(side.people[0]), b = forward_kinematics(side.people[1]);
  for (int t : {0, a.num_frames() / 2, a.num_frames() - 1}) {
    glm::vec3 d = b.frames[t][kPelvis] - a.frames[t][kPelvis];
    EXPECT_LT(std::abs(glm::dot(d, facing_at(a, t))), 0.35f);
    EXPECT_GT(std::sqrt(d.x * d.x + d.z * d.z), 0.45f);
  }
  PairScene follow = generate_pair_scene(3, 30.0f, "follow");
  JointMotion l = forward_kinematics(follow.people[0]), f = forward_kinematics(follow.people[1]);
  for (int t : {0, l.num_frames() / 2, l.num_frames() - 1})
    EXPECT_LT(glm::dot(f.frames[t][kPelvis] - l.frames[t][kPelvis], facing_at(l, t)), -0.8f);
}

TEST(Choreography, GroupScenesHaveThreeToTenPeopleApart) {
  for (const auto& kind : group_activity_names()) {
    GroupScene scene = generate_group_scene(4, 30.0f, kind);
    SCOPED_TRACE(kind);
    ASSERT_GE(scene.people.size(), 3u);
    ASSERT_LE(scene.people.size(), 10u);
    ASSERT_GE(scene.captions.size(), 3u);
    std::vector<JointMotion> joints;
    for (const auto& m : scene.people) joints.push_back(forward_kinematics(m));
    for (size_t i = 0; i < joints.size(); ++i)
      for (size_t j = i + 1; j < joints.size(); ++j) EXPECT_GT(min_pelvis_distance(joints[i], joints[j]), 0.35f);
    EXPECT_LT(physics(scene.people).ground_penetration_m, 0.02);
  }
  EXPECT_EQ(generate_group_scene(5, 30.0f, "line up", 7).people.size(), 7u);
  EXPECT_THROW(generate_group_scene(5, 30.0f, "line up", 2), InvalidArgument);
}

// "Five people clap together": everyone in the scene does the action, not
// only the first person (a group caption names what every person does).
TEST(Choreography, CollectiveGroupScenesGiveEveryoneTheAction) {
  for (uint64_t seed = 0; seed < 4; ++seed) {
    auto all_people = [&](const std::string& kind, auto does) {
      GroupScene scene = generate_group_scene(seed, 20.0f, kind, 5);
      SCOPED_TRACE(kind + ": " + scene.captions.front());
      for (const auto& person : scene.people) EXPECT_TRUE(does(forward_kinematics(person)));
    };
    all_people("clap together", [](const JointMotion& m) {
      float closest = 1e9f;
      for (const auto& f : m.frames) closest = std::min(closest, glm::length(f[kLeftWrist] - f[kRightWrist]));
      return closest < 0.12f;
    });
    all_people("jump together", [](const JointMotion& m) {
      float low = 1e9f, high = -1e9f;
      for (const auto& f : m.frames) low = std::min(low, f[kPelvis].y), high = std::max(high, f[kPelvis].y);
      return high - m.frames[0][kPelvis].y > 0.08f;
    });
    all_people("wave together", [](const JointMotion& m) {
      for (const auto& f : m.frames)
        if (f[kLeftWrist].y > f[kHead].y || f[kRightWrist].y > f[kHead].y) return true;
      return false;
    });
    all_people("bow together", [](const JointMotion& m) {
      // The neck leans out over the pelvis (the shallowest bows on a small body: about 0.11 m; standing: a few cm).
      auto lean = [](const JointPositions& f) { return std::hypot(f[kNeck].x - f[kPelvis].x, f[kNeck].z - f[kPelvis].z); };
      float most = 0.0f;
      for (const auto& f : m.frames) most = std::max(most, lean(f) - lean(m.frames[0]));
      return most > 0.08f;
    });
  }
}

// "Two people shake hands, then a third walks up and waves": the newcomer
// walks toward the pair, stops beside it and does what the captions say.
TEST(Choreography, NewcomersWalkUpToThePairAndAct) {
  int waves = 0;
  for (uint64_t seed = 0; seed < 12; ++seed) {
    GroupScene scene = generate_group_scene(seed, 30.0f, "join a pair", 3);
    SCOPED_TRACE(scene.captions.front());
    ASSERT_EQ(scene.people.size(), 3u);
    std::vector<JointMotion> j;
    for (const auto& m : scene.people) j.push_back(forward_kinematics(m));
    const int last = j[2].num_frames() - 1;
    auto ground = [](glm::vec3 v) { return glm::vec3(v.x, 0.0f, v.z); };
    const glm::vec3 meeting = ground(0.5f * (j[0].frames[last][kPelvis] + j[1].frames[last][kPelvis]));
    const float start = glm::length(ground(j[2].frames[0][kPelvis]) - meeting),
                end = glm::length(ground(j[2].frames[last][kPelvis]) - meeting);
    EXPECT_GT(start - end, 1.0f);
    EXPECT_GT(end, 0.8f);
    // From the first person's left, as seen looking at the second: the same side in every scene.
    const glm::vec3 axis = ground(j[1].frames[last][kPelvis] - j[0].frames[last][kPelvis]);
    const glm::vec3 left = glm::normalize(glm::vec3(axis.z, 0.0f, -axis.x));
    EXPECT_GT(glm::dot(ground(j[2].frames[0][kPelvis]) - meeting, left), 0.8f * start);
    EXPECT_LT(end, 1.7f);
    // Facing the pair once there.
    EXPECT_GT(glm::dot(facing_at(j[2], last), glm::normalize(meeting - ground(j[2].frames[last][kPelvis]))), 0.7f);
    for (const auto& c : scene.captions) EXPECT_NE(c.find("walk"), std::string::npos) << c;
    const bool waving = std::any_of(scene.captions.begin(), scene.captions.end(), [](const std::string& c) {
      return c.find("third person walks up and waves") != std::string::npos;
    });
    if (waving) {
      ++waves;
      int raised = 0;
      for (int t = 0; t <= last; ++t)
        raised += j[2].frames[t][kLeftWrist].y > j[2].frames[t][kLeftShoulder].y ||
                  j[2].frames[t][kRightWrist].y > j[2].frames[t][kRightShoulder].y;
      EXPECT_GT(raised, 10);
    }
  }
  EXPECT_GT(waves, 0);
  EXPECT_EQ(generate_group_scene(2, 30.0f, "join a pair", 4).people.size(), 4u);
  EXPECT_THROW(generate_group_scene(2, 30.0f, "join a pair", 5), InvalidArgument);
  // A random activity for more people than a pair and two newcomers is never this one.
  for (uint64_t seed = 0; seed < 30; ++seed) EXPECT_NE(generate_group_scene(seed, 30.0f, "", 6).activity, "join a pair");
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Choreography, SmallCorpusHasTheLayoutAndIsReproducible) {
  fs::path root = fs::temp_directory_path() / ("umf_corpus_test_" + std::to_string(::getpid()));
  fs::remove_all(root);
  CorpusOptions o;
  o.seed = 9;
  o.singles = 40;
  o.pairs = 20;
  o.groups = 3;
  o.threads = 2;
  o.out_dir = (root / "a").string();
  long last_done = 0;
  o.progress = [&](const CorpusProgress& p) { last_done = p.done; };
  CorpusStats stats = synthesize_corpus(o);
  EXPECT_EQ(last_done, 63);
  CorpusOptions o1 = o;
  o1.threads = 1;
  o1.progress = {};
  o1.out_dir = (root / "b").string();
  synthesize_corpus(o1);

  fs::path a = root / "a";
  for (const char* f : {"humanml3d/train.txt", "humanml3d/val.txt", "humanml3d/test.txt", "humanml3d/Mean.npy",
                        "humanml3d/Std.npy", "humanml3d/new_joints/000000.npy", "humanml3d/new_joint_vecs/000039.npy",
                        "humanml3d/texts/000007.txt", "interhuman/motions_processed/person1/1.npy",
                        "interhuman/motions_processed/person2/20.npy", "interhuman/annots/5.txt",
                        "interhuman/split/train.txt", "interhuman/split/ignore_list.txt", "groups/split/test.txt",
                        "groups/motions_processed/person3/1.npy", "stats.json"})
    EXPECT_TRUE(fs::exists(a / f)) << f;
  EXPECT_EQ(read_text(a / "interhuman/split/ignore_list.txt"), "");
  EXPECT_EQ(read_split((a / "groups/split/test.txt").string()).size(), 3u);
  size_t listed = 0;
  for (const char* s : {"train", "val", "test"}) listed += read_split((a / "humanml3d" / (std::string(s) + ".txt")).string()).size();
  EXPECT_EQ(listed, 40u);
  EXPECT_GT(read_split((a / "humanml3d/train.txt").string()).size(), 20u);
  FloatArray mean = read_npy((a / "humanml3d/Mean.npy").string());
  ASSERT_EQ(mean.shape, std::vector<int64_t>{263});
  FloatArray vecs = read_npy((a / "humanml3d/new_joint_vecs/000003.npy").string());
  EXPECT_EQ(vecs.dim(1), 263);
  FloatArray p2 = read_npy((a / "interhuman/motions_processed/person2/3.npy").string());
  EXPECT_EQ(p2.dim(1), 262);
  // Person 1 is canonical at frame 0: pelvis above the origin.
  FloatArray p1 = read_npy((a / "interhuman/motions_processed/person1/3.npy").string());
  EXPECT_NEAR(p1.row(0)[0], 0.0f, 1e-4f);
  EXPECT_NEAR(p1.row(0)[2], 0.0f, 1e-4f);
  auto captions = read_humanml3d_captions((a / "humanml3d/texts/000007.txt").string());
  EXPECT_GE(captions.size(), 3u);
  int total = 0;
  for (const auto& [name, n] : stats.interactions) total += n;
  EXPECT_EQ(total, 20);

  // Byte-identical with one thread.
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    fs::path rel = fs::relative(entry.path(), a);
    ASSERT_TRUE(fs::exists(root / "b" / rel)) << rel;
    EXPECT_EQ(read_text(entry.path()), read_text(root / "b" / rel)) << rel;
  }
  fs::remove_all(root);
}

// Train groups come after the test groups in the same stream: the test scenes
// (the zero-shot evaluation) and every other file stay byte for byte what a
// corpus without them holds.
TEST(Choreography, TrainGroupsLeaveTheRestOfTheCorpusUnchanged) {
  fs::path root = fs::temp_directory_path() / ("umf_corpus_groups_" + std::to_string(::getpid()));
  fs::remove_all(root);
  CorpusOptions o;
  o.seed = 4;
  o.singles = 6;
  o.pairs = 4;
  o.groups = 2;
  o.threads = 2;
  o.out_dir = (root / "plain").string();
  synthesize_corpus(o);
  CorpusOptions with = o;
  with.train_groups = 3;
  with.out_dir = (root / "with").string();
  CorpusStats stats = synthesize_corpus(with);
  EXPECT_EQ(stats.groups, 2);
  EXPECT_EQ(stats.train_groups, 3);

  const fs::path plain = root / "plain", more = root / "with";
  EXPECT_EQ(read_split((more / "groups/split/test.txt").string()), (std::vector<std::string>{"1", "2"}));
  EXPECT_EQ(read_split((more / "groups/split/train.txt").string()), (std::vector<std::string>{"3", "4", "5"}));
  EXPECT_TRUE(read_split((more / "groups/split/val.txt").string()).empty());
  for (const auto& entry : fs::recursive_directory_iterator(plain)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), plain);
    if (rel == "stats.json" || rel.parent_path() == "groups/split") continue;
    ASSERT_TRUE(fs::exists(more / rel)) << rel;
    EXPECT_EQ(read_text(entry.path()), read_text(more / rel)) << rel;
  }
  // The train scenes are group scenes of their own: 3-10 people, captioned.
  LoadOptions load;
  load.split = "train";
  auto scenes = load_interhuman((more / "groups").string(), load);
  ASSERT_EQ(scenes.size(), 3u);
  for (const auto& scene : scenes) {
    EXPECT_GE(scene.people.size(), 3u);
    EXPECT_LE(scene.people.size(), 10u);
    EXPECT_FALSE(scene.captions.empty());
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace umf
