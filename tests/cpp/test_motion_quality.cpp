// Motion quality from joint positions: a walk whose stance foot stays put and
// whose feet swing apart and lift scores as walking; the same body gliding
// with its feet together scores as gliding; a one-frame pop stands out.
#include <cmath>

#include <gtest/gtest.h>

#include "umf/core/motion_quality.h"
#include "umf/error.h"
#include "umf/retarget/skeleton.h"

using namespace umf;

namespace {
constexpr float kFps = 20.0f;
constexpr double kSpeed = 1.2;   // m/s
constexpr double kPeriod = 1.0;  // s per gait cycle: two steps

// A standing pose around the pelvis, with the feet placed by the caller.
JointPositions pose(const glm::vec3& pelvis, const glm::vec3& left_ankle, const glm::vec3& right_ankle) {
  JointPositions p{};
  for (int j = 0; j < kNumJoints; ++j) p[j] = pelvis + glm::vec3(0.0f, 0.1f * j / kNumJoints, 0.0f);
  p[kLeftAnkle] = left_ankle;
  p[kRightAnkle] = right_ankle;
  // Toe joints in front of and below the ankles.
  p[kLeftFoot] = left_ankle + glm::vec3(0.12f, -0.06f, 0.0f);
  p[kRightFoot] = right_ankle + glm::vec3(0.12f, -0.06f, 0.0f);
  return p;
}

// One foot over time: planted for the first half of its cycle, then a swing
// that eases forward by a stride and lifts it.
glm::vec3 foot(double t, double phase_offset, float side) {
  const double cycles = t / kPeriod + phase_offset;
  const double k = std::floor(cycles), phase = cycles - k;
  const double stride = kSpeed * kPeriod;
  double x = k * stride - 0.5 * stride * phase_offset, y = 0.08;
  if (phase >= 0.5) {
    const double s = (phase - 0.5) / 0.5;
    x += stride * (3 * s * s - 2 * s * s * s);
    y += 0.15 * std::sin(M_PI * s);
  }
  return {static_cast<float>(x), static_cast<float>(y), side};
}

JointMotion walk(double seconds) {
  JointMotion m;
  m.fps = kFps;
  for (int t = 0; t < static_cast<int>(seconds * kFps); ++t) {
    const double s = t / static_cast<double>(kFps);
    m.frames.push_back(pose({static_cast<float>(kSpeed * s), 0.9f, 0.0f}, foot(s, 0.0, 0.1f), foot(s, 0.5, -0.1f)));
  }
  return m;
}

JointMotion glide(double seconds) {
  JointMotion m;
  m.fps = kFps;
  for (int t = 0; t < static_cast<int>(seconds * kFps); ++t) {
    const float x = static_cast<float>(kSpeed * t / kFps);
    m.frames.push_back(pose({x, 0.9f, 0.0f}, {x, 0.08f, 0.1f}, {x, 0.08f, -0.1f}));
  }
  return m;
}
}  // namespace

TEST(MotionQuality, AWalkKeepsItsStanceFootAndSwingsItsFeet) {
  const MotionQuality q = measure_motion_quality(walk(6.0));
  EXPECT_LT(q.skating_ratio, 0.05);
  EXPECT_LT(q.stance_foot_speed_m_s, 0.1);
  EXPECT_NEAR(q.body_speed_m_s, kSpeed, 0.02);
  // The ankles pass each other (0.2 m apart, the legs' spacing) and come
  // half a stride (0.6 m) apart, one ahead of the other.
  EXPECT_GT(q.ankle_swing_m, 0.5);
  EXPECT_NEAR(q.cadence_hz, 2.0 / kPeriod, 0.25);
  EXPECT_GT(q.foot_lift_m, 0.1);
  EXPECT_LT(q.jerk_peak_ratio, 3.0);
}

TEST(MotionQuality, AGlideIsSeenAsGliding) {
  const MotionQuality q = measure_motion_quality(glide(6.0));
  EXPECT_GT(q.skating_ratio, 0.95);  // toes 2 cm up, moving at 1.2 m/s
  EXPECT_NEAR(q.stance_foot_speed_m_s, kSpeed, 0.02);
  EXPECT_LT(q.ankle_swing_m, 0.01);
  EXPECT_NEAR(q.ankle_gap_m, 0.2, 1e-3);
  EXPECT_EQ(q.cadence_hz, 0.0);
  EXPECT_LT(q.foot_lift_m, 0.01);
}

TEST(MotionQuality, AOneFramePopStandsOut) {
  JointMotion m = walk(6.0);
  for (auto& p : m.frames[60]) p.y += 0.05f;
  const MotionQuality q = measure_motion_quality(m);
  EXPECT_GT(q.jerk_peak_ratio, 3.0);
  EXPECT_NEAR(q.jerk_peak_frame, 60, 2);
}

TEST(MotionQuality, SummaryAveragesAndKeepsTheWorstPop) {
  const auto a = measure_motion_quality(walk(4.0)), b = measure_motion_quality(glide(4.0));
  const auto s = summarize_motion_quality({a, b});
  EXPECT_EQ(s.people, 2);
  EXPECT_NEAR(s.mean.skating_ratio, 0.5 * (a.skating_ratio + b.skating_ratio), 1e-12);
  EXPECT_EQ(s.jerk_peak_ratio_max, std::max(a.jerk_peak_ratio, b.jerk_peak_ratio));
}

TEST(MotionQuality, TooShortOrNoFpsIsRefused) {
  JointMotion m = walk(0.2);
  EXPECT_THROW(measure_motion_quality(m), InvalidArgument);
  m = walk(2.0);
  m.fps = 0.0f;
  EXPECT_THROW(measure_motion_quality(m), InvalidArgument);
}
