// What a viewer sees in a motion, measured from joint positions alone, the
// same way for real and generated motion (never from a model's own contact
// labels): foot skating, how far the feet swing apart and how often, how high
// they lift, whether the stance foot stays put, and pops. Torch-free.
#pragma once

#include <string>
#include <vector>

#include "umf/retarget/kinematics.h"

namespace umf {

// The thresholds of the foot-skating ratio as the text-to-motion literature
// computes it (GMD, OmniControl: toe joints, 5 cm, 0.5 m/s over a frame and
// over a 5-frame window at 20 fps).
struct SkatingRule {
  float contact_height_m = 0.05f;  // a toe joint this close to the floor (y = 0) in both frames is down
  float speed_m_s = 0.5f;          // and skates when it moves faster than this horizontally
  float window_s = 0.25f;          // over a frame and over the mean of this window (5 frames at 20 fps)
};

// One person's figures.
struct MotionQuality {
  int frames = 0;
  float fps = 0.0f;
  double body_speed_m_s = 0;       // mean horizontal pelvis speed
  double travel_m = 0;             // horizontal distance from the first to the last pelvis
  // Share of frame transitions in which either toe joint skates (SkatingRule).
  double skating_ratio = 0;
  // The horizontal ankle-to-ankle distance: its 5th-95th percentile range
  // (walking swings it 0.4-0.8 m; legs kept together, a few cm) and mean.
  double ankle_swing_m = 0;
  double ankle_gap_m = 0;
  // Steps per second: maxima of that distance that rise at least 5 cm above
  // the minima on either side.
  double cadence_hz = 0;
  // Mean over both ankles of the 5th-95th percentile range of height.
  double foot_lift_m = 0;
  // Median horizontal speed of the lower ankle: about 0 when a stance foot
  // is planted, the body's speed when the feet glide.
  double stance_foot_speed_m_s = 0;
  // The largest frame's mean joint jerk (third difference, m/s^3) over the
  // clip's own 95th percentile, and that frame (a pop stands far above 1).
  double jerk_peak_ratio = 0;
  int jerk_peak_frame = -1;
};

// Throws InvalidArgument for fewer than 6 frames or a non-positive fps.
MotionQuality measure_motion_quality(const JointMotion& motion, const SkatingRule& rule = {});

// Means of a set of people's figures (jerk_peak_ratio: the largest).
struct MotionQualitySummary {
  int people = 0;
  MotionQuality mean;
  double jerk_peak_ratio_max = 0;
  std::string to_json() const;
};
MotionQualitySummary summarize_motion_quality(const std::vector<MotionQuality>& figures);

}  // namespace umf
