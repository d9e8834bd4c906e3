// The physical validity metrics against motions whose figures are known.
#include <cmath>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "umf/core/features.h"
#include "umf/core/physics_check.h"
#include "umf/retarget/agent_separation.h"

using namespace umf;

namespace {

// A rest-pose body moved along x by offset(t) (metres) for T frames at 30 fps.
template <typename F>
JointMotion moving_rest_body(int frames, F offset, float lower_by = 0.0f) {
  JointMotion m;
  m.fps = 30.0f;
  auto rest = smpl_reference_skeleton().rest_positions();
  for (int t = 0; t < frames; ++t) {
    auto p = rest;
    for (auto& q : p) q += glm::vec3(offset(t), -lower_by, 0.0f);
    m.frames.push_back(p);
  }
  return m;
}

MotionClip clip_of(const std::vector<JointMotion>& people) {
  MotionClip c;
  c.fps = 30.0f;
  for (const auto& p : people) c.people.push_back(features_from_positions(p));
  return c;
}

}  // namespace

TEST(PhysicsCheck, StillBodyIsClean) {
  auto clip = clip_of({moving_rest_body(30, [](int) { return 0.0f; })});
  ClipPhysics p = measure_clip_physics(clip);
  EXPECT_EQ(p.frames, 29);
  EXPECT_LT(p.bone_drift_m, 1e-6);
  EXPECT_EQ(p.contact_frames, 28 * 4);  // sliding needs the next row
  EXPECT_LT(p.foot_slide_sum_m, 1e-9);
  EXPECT_EQ(p.ground_penetration_m, 0.0);
  EXPECT_LT(p.jerk_sum / p.jerk_samples, 1e-2);  // float rounding over dt^3
}

TEST(PhysicsCheck, SlidingFeetAreMeasuredPerContactFrame) {
  // 5 mm per frame is slow enough to count as contact under the InterHuman rule.
  auto clip = clip_of({moving_rest_body(40, [](int t) { return 0.005f * t; })});
  PhysicsReport r = summarize_physics({clip}, 1);
  EXPECT_EQ(r.contact_frames, 38 * 4);  // the last feature row has no next frame
  EXPECT_NEAR(r.foot_slide_m_per_frame, 0.005, 1e-5);
  EXPECT_TRUE(r.failures().empty());
  PhysicsThresholds strict;
  strict.foot_slide_m_per_frame = 0.004;
  ASSERT_EQ(r.failures(strict).size(), 1u);
  EXPECT_NE(r.failures(strict)[0].find("foot sliding"), std::string::npos);
}

TEST(PhysicsCheck, GroundPenetrationIsTheDeepestJoint) {
  // The foot joint rests 2 cm above the ground: lowering by 3.5 cm puts it 1.5 cm under.
  auto clip = clip_of({moving_rest_body(20, [](int) { return 0.0f; }, 0.035f)});
  ClipPhysics p = measure_clip_physics(clip);
  EXPECT_NEAR(p.ground_penetration_m, 0.015, 1e-5);
  PhysicsReport r = summarize_physics({clip}, 1);
  EXPECT_TRUE(r.failures().empty());
  clip = clip_of({moving_rest_body(20, [](int) { return 0.0f; }, 0.06f)});
  r = summarize_physics({clip}, 1);
  ASSERT_FALSE(r.failures().empty());
  EXPECT_NE(r.failures()[0].find("ground penetration"), std::string::npos);
}

TEST(PhysicsCheck, BoneDriftAndJerk) {
  auto m = moving_rest_body(30, [](int t) { return 0.0f; });
  m.frames[10][kLeftWrist] += glm::normalize(m.frames[10][kLeftWrist] - m.frames[10][kLeftElbow]) * 0.002f;
  ClipPhysics p = measure_clip_physics(clip_of({m}));
  EXPECT_NEAR(p.bone_drift_m, 0.002, 1e-5);
  // x = c t^3 has constant jerk 6c (t in seconds).
  const float c = 0.5f;
  auto cubic = moving_rest_body(30, [c](int t) { float s = t / 30.0f; return c * s * s * s; });
  p = measure_clip_physics(clip_of({cubic}));
  EXPECT_NEAR(p.jerk_sum / p.jerk_samples, 6.0 * c, 0.05);
}

TEST(PhysicsCheck, CapsuleOverlapBetweenPeople) {
  auto rest = smpl_reference_skeleton().rest_positions();
  // Identical bodies overlap by the two thickest radii.
  EXPECT_NEAR(capsule_overlap(rest, rest), 0.22, 1e-5);
  double previous = 1e9;
  for (float dz = 0.0f; dz < 1.0f; dz += 0.05f) {
    auto other = rest;
    for (auto& q : other) q.z += dz;
    double o = capsule_overlap(rest, other);
    EXPECT_LE(o, previous + 1e-9) << dz;
    previous = o;
  }
  auto far = rest;
  for (auto& q : far) q.z += 0.6f;
  EXPECT_EQ(capsule_overlap(rest, far), 0.0);

  MotionClip pair = clip_of({moving_rest_body(10, [](int) { return 0.0f; }),
                             moving_rest_body(10, [](int) { return 0.1f; })});
  PhysicsReport r = summarize_physics({pair}, 2);
  EXPECT_EQ(r.people, 2);
  EXPECT_GT(r.interpenetration_mean_m, 0.1);
  EXPECT_NEAR(r.deep_contact_fraction, 1.0, 1e-9);
}

TEST(PhysicsCheck, ClosestTrunkGapPerSceneAndItsQuantiles) {
  const auto rest = smpl_reference_skeleton().rest_positions();
  // Side by side, the second person stepping away along x from `start` metres.
  auto pair_from = [&](float start) {
    return clip_of({moving_rest_body(10, [](int) { return 0.0f; }),
                    moving_rest_body(10, [&](int t) { return start + 0.02f * t; })});
  };
  auto gap_at = [&](float dx) {
    auto other = rest;
    for (auto& q : other) q.x += dx;
    return trunk_gap(rest, other);
  };
  ClipPhysics near = measure_clip_physics(pair_from(0.6f));
  EXPECT_NEAR(near.closest_trunk_gap_m, gap_at(0.6f), 1e-4);  // the first frame is the closest
  EXPECT_GT(near.closest_trunk_gap_m, 0.0);
  MotionClip one = clip_of({moving_rest_body(10, [](int) { return 0.0f; })});
  EXPECT_TRUE(std::isinf(measure_clip_physics(one).closest_trunk_gap_m));

  // One person's clip is left out of the quantiles; of three pairs the median is the middle one.
  PhysicsReport r = summarize_physics({pair_from(0.9f), one, pair_from(0.6f), pair_from(1.2f)}, 2);
  EXPECT_EQ(r.multi_person_clips, 3);
  EXPECT_NEAR(r.trunk_gap_median_m, gap_at(0.9f), 1e-4);
  EXPECT_NEAR(r.trunk_gap_p5_m, gap_at(0.6f), 1e-4);
  EXPECT_NE(r.to_table().find("closest trunk gap"), std::string::npos);
  EXPECT_NE(r.to_json().find("closest_trunk_gap_median_cm"), std::string::npos);
  EXPECT_EQ(r.group_clips, 0);
  EXPECT_EQ(r.to_table().find("third or later"), std::string::npos);

  // Three people: the gap to the third counts, the first two's closer one does not.
  MotionClip three = clip_of({moving_rest_body(10, [](int) { return 0.0f; }), moving_rest_body(10, [](int) { return 0.6f; }),
                              moving_rest_body(10, [](int) { return 1.5f; })});
  ClipPhysics c = measure_clip_physics(three);
  EXPECT_NEAR(c.closest_trunk_gap_m, gap_at(0.6f), 1e-4);
  EXPECT_NEAR(c.closest_later_gap_m, gap_at(0.9f), 1e-4);
  PhysicsReport g = summarize_physics({three, pair_from(0.6f)}, 2);
  EXPECT_EQ(g.group_clips, 1);
  EXPECT_NEAR(g.later_gap_min_m, gap_at(0.9f), 1e-4);
  EXPECT_NE(g.to_table().find("third or later"), std::string::npos);
}
