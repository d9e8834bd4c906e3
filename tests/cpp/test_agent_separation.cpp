// Keeping people apart: overlapping trunks are shifted apart horizontally and
// smoothly, poses and heights are untouched, people who are already apart or
// touch only with their hands are left exactly as they were.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "umf/error.h"
#include "umf/retarget/agent_separation.h"
#include "umf/retarget/body_capsules.h"
#include "umf/retarget/skeleton.h"

using namespace umf;

namespace {

// A rest-pose body whose pelvis follows x(t), z(t).
AgentMotion walker(int frames, const std::function<glm::vec2(int)>& path) {
  AgentMotion a;
  a.joints.fps = 20.0f;
  const auto rest = smpl_reference_skeleton().rest_positions();
  for (int t = 0; t < frames; ++t) {
    auto pose = rest;
    const glm::vec2 p = path(t);
    for (auto& j : pose) j += glm::vec3(p.x - rest[0].x, 0.0f, p.y - rest[0].z);
    a.joints.frames.push_back(pose);
  }
  return a;
}

Scene scene_of(std::vector<AgentMotion> agents) {
  Scene s;
  s.fps = 20.0f;
  s.agents = std::move(agents);
  return s;
}

double worst_trunk_overlap(const Scene& s) {
  double worst = 0.0;
  for (int t = 0; t < s.num_frames(); ++t)
    for (size_t a = 0; a < s.agents.size(); ++a)
      for (size_t b = a + 1; b < s.agents.size(); ++b)
        worst = std::max(worst, trunk_overlap(s.agents[a].joints.frames[t], s.agents[b].joints.frames[t]));
  return worst;
}

// Every joint of every frame moved by the same horizontal vector as the pelvis.
void expect_rigid_horizontal_shift(const Scene& before, const Scene& after) {
  for (size_t k = 0; k < before.agents.size(); ++k)
    for (int t = 0; t < before.num_frames(); ++t) {
      const auto& p = before.agents[k].joints.frames[t];
      const auto& q = after.agents[k].joints.frames[t];
      const glm::vec3 shift = q[0] - p[0];
      EXPECT_NEAR(shift.y, 0.0f, 1e-6f);
      for (int j = 0; j < kNumJoints; ++j) EXPECT_LT(glm::length((q[j] - p[j]) - shift), 1e-5f) << k << " " << t << " " << j;
    }
}

}  // namespace

TEST(AgentSeparation, CoincidentPeopleEndApartWithTheirPosesKept) {
  // Three people on one spot, walking together: the worst case of a collapsed group.
  auto path = [](int t) { return glm::vec2(0.0f, 0.02f * t); };
  Scene before = scene_of({walker(60, path), walker(60, path), walker(60, path)});
  ASSERT_GT(worst_trunk_overlap(before), 0.2);
  Scene after = before;
  SeparationOptions o;
  auto report = separate_agents(after, o);
  EXPECT_GT(report.overlap_before_m, 0.2);
  // Measured with frames and pairs skipped where the reaches cannot overlap more: the same worst overlap.
  EXPECT_NEAR(report.overlap_before_m, worst_trunk_overlap(before), 1e-5);
  EXPECT_LE(report.overlap_after_m, o.tolerance_m);
  EXPECT_LE(worst_trunk_overlap(after), o.tolerance_m + 1e-4);
  expect_rigid_horizontal_shift(before, after);
  // A constant overlap gives a (nearly) constant shift: nobody jitters.
  for (size_t k = 0; k < after.agents.size(); ++k)
    for (int t = 1; t < after.num_frames(); ++t) {
      glm::vec3 d0 = after.agents[k].joints.frames[t - 1][0] - before.agents[k].joints.frames[t - 1][0];
      glm::vec3 d1 = after.agents[k].joints.frames[t][0] - before.agents[k].joints.frames[t][0];
      EXPECT_LT(glm::length(d1 - d0), 0.01f) << k << " " << t;
    }
  // Without the before-measure (as generation runs it): the same people, that figure left at 0.
  Scene unmeasured = before;
  o.measure_overlap_before = false;
  const auto quiet = separate_agents(unmeasured, o);
  EXPECT_EQ(quiet.overlap_before_m, 0.0);
  EXPECT_EQ(quiet.overlap_after_m, report.overlap_after_m);
  EXPECT_EQ(quiet.iterations, report.iterations);
  for (size_t k = 0; k < after.agents.size(); ++k)
    for (int t = 0; t < after.num_frames(); ++t)
      EXPECT_EQ(unmeasured.agents[k].joints.frames[t], after.agents[k].joints.frames[t]) << k << " " << t;
}

TEST(AgentSeparation, PeopleWhoAreApartOrTouchOnlyWithHandsAreUntouched) {
  const auto rest = smpl_reference_skeleton().rest_positions();
  // 2 m apart.
  Scene far = scene_of({walker(20, [](int) { return glm::vec2(0.0f); }), walker(20, [](int) { return glm::vec2(2.0f, 0.0f); })});
  Scene kept = far;
  auto report = separate_agents(kept);
  EXPECT_EQ(report.overlap_before_m, 0.0);
  EXPECT_EQ(report.largest_shift_m, 0.0);
  for (int t = 0; t < 20; ++t) EXPECT_EQ(kept.agents[1].joints.frames[t], far.agents[1].joints.frames[t]);

  // Face to face with arms reaching into the other's space: hands overlap, trunks do not.
  const float arm_span = glm::length(rest[kLeftWrist] - rest[kRightWrist]);
  Scene hands = scene_of({walker(10, [](int) { return glm::vec2(0.0f); }),
                          walker(10, [&](int) { return glm::vec2(0.5f * arm_span + 0.05f, 0.0f); })});
  ASSERT_GT(capsule_overlap(hands.agents[0].joints.frames[0], hands.agents[1].joints.frames[0]), 0.0);
  ASSERT_EQ(trunk_overlap(hands.agents[0].joints.frames[0], hands.agents[1].joints.frames[0]), 0.0);
  Scene after = hands;
  EXPECT_EQ(separate_agents(after).largest_shift_m, 0.0);

  // One person: nothing to do.
  Scene one = scene_of({walker(5, [](int) { return glm::vec2(0.0f); })});
  EXPECT_EQ(separate_agents(one).iterations, 0);
}

TEST(AgentSeparation, WalkingThroughSomeoneBecomesWalkingPast) {
  // Person 2 walks straight through person 1, who stands still: exactly
  // through the middle, 1 cm to the side, and half a frame out of phase.
  const int T = 80;
  for (glm::vec2 offset : {glm::vec2(0.0f), glm::vec2(0.01f, 0.0f), glm::vec2(0.0f, -0.025f)}) {
    SCOPED_TRACE(testing::Message() << "offset " << offset.x << ", " << offset.y);
    Scene before = scene_of({walker(T, [](int) { return glm::vec2(0.0f); }),
                             walker(T, [&](int t) { return offset + glm::vec2(0.0f, -2.0f + 0.05f * t); })});
    ASSERT_GT(worst_trunk_overlap(before), 0.15);
    Scene after = before;
    auto report = separate_agents(after);
    EXPECT_TRUE(report.converged);
    EXPECT_LE(worst_trunk_overlap(after), SeparationOptions{}.tolerance_m + 1e-4);
    EXPECT_LE(report.overlap_after_m, SeparationOptions{}.tolerance_m);
    // Stepping aside needs about the two bodies' width, not more.
    EXPECT_LT(report.largest_shift_m, 0.4);
    expect_rigid_horizontal_shift(before, after);
    // Far from the crossing (first and last frames) the people are barely moved.
    for (int k = 0; k < 2; ++k)
      for (int t : {0, T - 1}) EXPECT_LT(glm::length(after.agents[k].joints.frames[t][0] - before.agents[k].joints.frames[t][0]), 0.02f);
    // Deterministic.
    Scene again = before;
    separate_agents(again);
    for (int t = 0; t < T; ++t) EXPECT_EQ(again.agents[1].joints.frames[t], after.agents[1].joints.frames[t]);
  }
}

// Two people walking side by side with their pelvises 30 cm apart: the
// spines' capsules do not touch, the shoulders do. They end at least a
// shoulder width apart, and shoulder to shoulder no closer than the clearance.
TEST(AgentSeparation, SideBySideWalkersKeepTheirShoulderWidth) {
  const int T = 40;
  const auto rest = smpl_reference_skeleton().rest_positions();
  Scene before = scene_of({walker(T, [](int t) { return glm::vec2(0.0f, 0.05f * t); }),
                           walker(T, [](int t) { return glm::vec2(0.3f, 0.05f * t); })});
  ASSERT_GT(worst_trunk_overlap(before), 0.05);
  Scene after = before;
  const SeparationOptions o;
  auto report = separate_agents(after, o);
  EXPECT_TRUE(report.converged);
  expect_rigid_horizontal_shift(before, after);
  // The left shoulder of the person on the right against the right shoulder of the other.
  const float shoulder_span = rest[kLeftShoulder].x - rest[kRightShoulder].x;
  const float radii = bone_radius(kLeftShoulder) + bone_radius(kRightShoulder);
  for (int t = 0; t < T; ++t) {
    const auto& a = after.agents[0].joints.frames[t];
    const auto& b = after.agents[1].joints.frames[t];
    const float apart = std::abs(b[kPelvis].x - a[kPelvis].x);
    EXPECT_GT(apart, shoulder_span + radii + o.clearance_m - o.tolerance_m - 1e-4f) << t;
    // Still beside each other, walking together: only pushed sideways.
    EXPECT_NEAR(b[kPelvis].z, a[kPelvis].z, 1e-4f) << t;
  }
}

namespace {

// Agent `a` turned half round about its pelvis, so that it faces -Z.
AgentMotion turned_around(AgentMotion a) {
  for (auto& pose : a.joints.frames) {
    const glm::vec3 pelvis = pose[kPelvis];
    for (auto& j : pose) j = glm::vec3(2.0f * pelvis.x - j.x, j.y, 2.0f * pelvis.z - j.z);
  }
  return a;
}

// Two people face to face, their pelvises `distance` apart along Z.
Scene face_to_face(float distance) {
  return scene_of({walker(20, [](int) { return glm::vec2(0.0f); }),
                   turned_around(walker(20, [&](int) { return glm::vec2(0.0f, distance); }))});
}

}  // namespace

// The clearance is a least gap, not only a margin for people who overlap:
// two people standing chest to chest without touching are moved to it;
// people as close as the corpus's hugs (pelvises 35-39 cm apart) are not moved.
TEST(AgentSeparation, PeopleCloserThanTheClearanceAreMovedToIt) {
  const SeparationOptions o;
  Scene close = face_to_face(0.26f);
  const double gap_before = trunk_gap(close.agents[0].joints.frames[0], close.agents[1].joints.frames[0]);
  ASSERT_GT(gap_before, 0.0);
  ASSERT_LT(gap_before, o.clearance_m - o.tolerance_m);
  Scene after = close;
  auto report = separate_agents(after, o);
  EXPECT_TRUE(report.converged);
  EXPECT_EQ(report.overlap_before_m, 0.0);
  EXPECT_GT(report.largest_shift_m, 0.0);
  expect_rigid_horizontal_shift(close, after);
  for (int t = 0; t < after.num_frames(); ++t)
    EXPECT_GE(trunk_gap(after.agents[0].joints.frames[t], after.agents[1].joints.frames[t]),
              o.clearance_m - o.tolerance_m - 1e-4) << t;

  Scene hug = face_to_face(0.35f);
  Scene kept = hug;
  EXPECT_EQ(separate_agents(kept, o).largest_shift_m, 0.0);
  for (int t = 0; t < hug.num_frames(); ++t) EXPECT_EQ(kept.agents[1].joints.frames[t], hug.agents[1].joints.frames[t]);
}

// A third person who stands at a hug's distance from the first of a touching
// pair is moved to the later-agent clearance, alone: the pair, and their
// contact, stay exactly as generated.
TEST(AgentSeparation, ALaterPersonKeepsTheWiderClearanceAndMovesAlone) {
  const SeparationOptions o;
  Scene scene = face_to_face(0.35f);  // the first two, close as a hug
  scene.agents.push_back(walker(20, [](int) { return glm::vec2(0.55f, 0.0f); }));  // 10 cm beside the first
  const double pair_gap = trunk_gap(scene.agents[0].joints.frames[0], scene.agents[1].joints.frames[0]);
  const double third_gap = trunk_gap(scene.agents[0].joints.frames[0], scene.agents[2].joints.frames[0]);
  ASSERT_GT(pair_gap, o.clearance_m);
  ASSERT_GT(third_gap, o.clearance_m);
  ASSERT_LT(third_gap, o.later_agent_clearance_m - o.tolerance_m);
  Scene after = scene;
  auto report = separate_agents(after, o);
  EXPECT_TRUE(report.converged);
  expect_rigid_horizontal_shift(scene, after);
  for (int k : {0, 1})
    for (int t = 0; t < scene.num_frames(); ++t) EXPECT_EQ(after.agents[k].joints.frames[t], scene.agents[k].joints.frames[t]);
  for (int t = 0; t < after.num_frames(); ++t)
    for (int k : {0, 1})
      EXPECT_GE(trunk_gap(after.agents[k].joints.frames[t], after.agents[2].joints.frames[t]),
                o.later_agent_clearance_m - o.tolerance_m - 1e-4) << k << " " << t;
}

// The gap is the overlap's negative where they overlap, and grows as one
// person steps away from the other.
TEST(AgentSeparation, TrunkGapIsMinusTheOverlapAndGrowsWithDistance) {
  const auto rest = smpl_reference_skeleton().rest_positions();
  double previous = -1e9;
  for (float dz = 0.0f; dz < 1.0f; dz += 0.02f) {
    auto behind = rest;
    for (auto& j : behind) j.z += dz;
    const double gap = trunk_gap(rest, behind), overlap = trunk_overlap(rest, behind);
    if (overlap > 0.0) EXPECT_NEAR(gap, -overlap, 1e-6) << dz;
    else EXPECT_GE(gap, 0.0) << dz;
    EXPECT_GE(gap, previous - 1e-6) << dz;
    previous = gap;
  }
  EXPECT_GT(previous, 0.5);
}

// trunk_gap against every pair of trunk, girdle and leg capsules measured one
// by one with closest_points: random poses (bones of any direction, some of
// them points, some pairs parallel), apart, touching and inside each other.
TEST(AgentSeparation, TrunkGapIsTheClosestOfAllCapsulePairs) {
  const int trunk[] = {kPelvis,   kLeftHip,    kRightHip,    kSpine1,       kSpine2,        kSpine3,
                       kNeck,     kHead,       kLeftCollar,  kRightCollar,  kLeftShoulder,  kRightShoulder,
                       kLeftKnee, kRightKnee,  kLeftAnkle,   kRightAnkle};
  const auto& parents = smpl_parents();
  auto brute_force = [&](const JointPositions& a, const JointPositions& b) {
    double gap = 1e9;
    for (int i : trunk)
      for (int j : trunk) {
        const glm::vec3 a0 = i == 0 ? a[0] : a[parents[i]], b0 = j == 0 ? b[0] : b[parents[j]];
        gap = std::min(gap, static_cast<double>(closest_points(a0, a[i], b0, b[j]).distance - bone_radius(i) -
                                                bone_radius(j)));
      }
    return gap;
  };
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  const auto rest = smpl_reference_skeleton().rest_positions();
  int touching = 0;
  for (int trial = 0; trial < 400; ++trial) {
    JointPositions a = rest, b = rest;
    for (int j = 0; j < kNumJoints; ++j) {
      a[j] += 0.15f * glm::vec3(unit(rng), unit(rng), unit(rng));
      b[j] += 0.15f * glm::vec3(unit(rng), unit(rng), unit(rng));
    }
    if (trial % 4 == 0) a[kSpine2] = a[kSpine1];                           // a bone of no length
    if (trial % 5 == 0) b[kLeftKnee] = b[kLeftHip] + glm::vec3(0, -0.4f, 0);  // parallel shins and thighs
    if (trial % 5 == 0) b[kLeftAnkle] = b[kLeftKnee] + glm::vec3(0, -0.4f, 0);
    const glm::vec3 offset(0.8f * unit(rng), 0.1f * unit(rng), 0.8f * unit(rng));
    for (auto& j : b) j += offset;
    const double expected = brute_force(a, b);
    touching += expected < 0.0;
    EXPECT_NEAR(trunk_gap(a, b), expected, 1e-5) << trial;
    EXPECT_NEAR(trunk_overlap(a, b), std::max(0.0, -expected), 1e-5) << trial;
  }
  EXPECT_GT(touching, 50);
  EXPECT_LT(touching, 350);
}

// A runner brushing past someone overlaps for a few frames only. Smoothing
// such a short push over 0.25 s would hand those frames a fraction of it per
// iteration; the separation still converges in a handful of iterations.
TEST(AgentSeparation, ABriefBrushConvergesInAFewIterations) {
  const int T = 60;
  Scene before = scene_of({walker(T, [](int) { return glm::vec2(0.0f); }),
                           walker(T, [](int t) { return glm::vec2(0.15f, -6.0f + 0.2f * t); })});
  ASSERT_GT(worst_trunk_overlap(before), 0.1);
  Scene after = before;
  auto report = separate_agents(after);
  EXPECT_TRUE(report.converged);
  EXPECT_LE(report.iterations, 10);
  EXPECT_LE(worst_trunk_overlap(after), SeparationOptions{}.tolerance_m + 1e-4);
  expect_rigid_horizontal_shift(before, after);
}

// Seven people crossing one spot at once: the pairs' contacts are found on
// several threads, and the shifts are the same to the bit on one thread or
// many.
TEST(AgentSeparation, TheResultIsTheSameOnAnyNumberOfThreads) {
  std::vector<AgentMotion> crowd;
  for (int k = 0; k < 7; ++k) {
    const float angle = 0.9f * static_cast<float>(k);
    const glm::vec2 heading(std::cos(angle), std::sin(angle));
    crowd.push_back(walker(60, [heading](int t) { return heading * (0.05f * static_cast<float>(t - 30)); }));
  }
  const Scene before = scene_of(crowd);
  Scene reference = before;
  SeparationOptions one_thread;
  one_thread.threads = 1;
  const SeparationReport expected = separate_agents(reference, one_thread);
  EXPECT_GT(expected.iterations, 1);
  EXPECT_GT(expected.largest_shift_m, 0.1);
  for (int threads : {2, 3, 8, 0}) {
    Scene s = before;
    SeparationOptions o;
    o.threads = threads;
    const SeparationReport report = separate_agents(s, o);
    EXPECT_EQ(report.iterations, expected.iterations) << threads;
    EXPECT_EQ(report.overlap_after_m, expected.overlap_after_m) << threads;
    for (size_t a = 0; a < s.agents.size(); ++a)
      for (int t = 0; t < s.num_frames(); ++t)
        ASSERT_EQ(s.agents[a].joints.frames[t], reference.agents[a].joints.frames[t]) << threads << " threads";
  }
}

// Every pair keeps its clearance at every frame: 5 cm for the first two,
// 20 cm between anyone later and everyone else.
void expect_clearances_kept(const Scene& s, const SeparationOptions& o) {
  for (size_t a = 0; a < s.agents.size(); ++a)
    for (size_t b = a + 1; b < s.agents.size(); ++b) {
      const double clearance = b >= 2 ? o.later_agent_clearance_m : o.clearance_m;
      for (int t = 0; t < s.num_frames(); ++t)
        ASSERT_GE(trunk_gap(s.agents[a].joints.frames[t], s.agents[b].joints.frames[t]), clearance - o.tolerance_m - 1e-4)
            << a << " " << b << " frame " << t;
    }
}

// Ten people milling about, all within a metre of one spot at once, each
// walking its own way: each later one is placed against those before it,
// and all end apart. Moving everyone at once, such crowds never settled
// (40 iterations, ten pairs still too close).
TEST(AgentSeparation, AMillingCrowdEndsApart) {
  std::vector<AgentMotion> crowd;
  for (int k = 0; k < 10; ++k) {
    const float angle = 2.4f * static_cast<float>(k);
    const glm::vec2 start = 0.5f * glm::vec2(std::cos(angle), std::sin(angle));
    const glm::vec2 heading(std::cos(1.7f * angle), std::sin(1.7f * angle));
    crowd.push_back(walker(100, [=](int t) { return start + heading * (0.02f * static_cast<float>(t - 50)); }));
  }
  const Scene before = scene_of(crowd);
  Scene after = before;
  const SeparationOptions o;
  const SeparationReport report = separate_agents(after, o);
  EXPECT_GT(report.overlap_before_m, 0.15);
  EXPECT_NEAR(report.overlap_before_m, worst_trunk_overlap(before), 1e-5);
  EXPECT_TRUE(report.converged);
  EXPECT_LE(report.overlap_after_m, 0.0);
  expect_rigid_horizontal_shift(before, after);
  expect_clearances_kept(after, o);
  // Nobody is sent far: the crowd fits within a few metres.
  EXPECT_LT(report.largest_shift_m, 2.5);
}

// A third person standing exactly between two others, with room for neither
// side: pushed out of one into the other, it has to leave the line between
// them instead.
TEST(AgentSeparation, APersonSqueezedBetweenTwoStepsOutOfTheLine) {
  Scene before = scene_of({walker(40, [](int) { return glm::vec2(-0.3f, 0.0f); }),
                           walker(40, [](int) { return glm::vec2(0.3f, 0.0f); }),
                           walker(40, [](int) { return glm::vec2(0.0f, 0.0f); })});
  Scene after = before;
  const SeparationOptions o;
  const SeparationReport report = separate_agents(after, o);
  EXPECT_TRUE(report.converged);
  expect_rigid_horizontal_shift(before, after);
  expect_clearances_kept(after, o);
  // The two who were apart already stay where they were.
  for (int k : {0, 1})
    for (int t = 0; t < before.num_frames(); ++t) EXPECT_EQ(after.agents[k].joints.frames[t], before.agents[k].joints.frames[t]);
  // Standing still, the third is moved by one offset, off the line (in Z).
  const glm::vec3 moved = after.agents[2].joints.frames[0][0] - before.agents[2].joints.frames[0][0];
  EXPECT_GT(std::abs(moved.z), 0.2f);
  for (int t = 1; t < after.num_frames(); ++t)
    EXPECT_LT(glm::length(after.agents[2].joints.frames[t][0] - before.agents[2].joints.frames[t][0] - moved), 0.01f) << t;
}

// Keeping apart skips a pair wherever its reaches (trunk_reach: the trunk
// joints' farthest horizontal offset plus 0.12 m) do not come deeper than a
// contact found already. That holds while no capsule radius passes 0.11 m:
// a contact is then 2 cm or more shallower than the reaches.
TEST(AgentSeparation, NoCapsuleIsWiderThanTheReachAllowsFor) {
  for (int j = 0; j < kNumJoints; ++j) EXPECT_LE(bone_radius(j), 0.11f) << smpl_joint_names()[j];
}

TEST(AgentSeparation, ScenesOfUnequalLengthAreRejected) {
  Scene bad = scene_of({walker(10, [](int) { return glm::vec2(0.0f); }), walker(8, [](int) { return glm::vec2(0.0f); })});
  EXPECT_THROW(separate_agents(bad), DataError);
}
