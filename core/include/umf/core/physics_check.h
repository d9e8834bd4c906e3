// Physical validity of motion data, measured without any learned model:
// bone-length drift, foot sliding during contact, ground penetration,
// penetration between people (bodies as capsules) and jerk. Used by
// `umf data check` on any data set and by the evaluation.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "umf/core/datasets.h"
#include "umf/retarget/body_capsules.h"  // capsule_overlap

namespace umf {

// Figures for one clip (all people of a scene).
struct ClipPhysics {
  int frames = 0;
  double bone_drift_m = 0;          // max over bones and people of |length - median length|
  double foot_slide_sum_m = 0;      // horizontal foot travel summed over contact frames
  int contact_frames = 0;           // foot-joint frames labelled in contact
  double ground_penetration_m = 0;  // deepest joint below y = 0
  double interpenetration_sum_m = 0;  // per-frame deepest capsule overlap, summed over frames
  double interpenetration_max_m = 0;
  int interpenetration_frames = 0;  // frames with two or more people
  int deep_contact_frames = 0;      // frames whose overlap exceeds 5 cm
  // Closest two people's trunk capsules come (trunk_gap, negative when they
  // overlap), over frames and pairs; infinite for one person.
  double closest_trunk_gap_m = std::numeric_limits<double>::infinity();
  // The same, over the pairs that include someone after the first two
  // people (what the generator's later-agent clearance is set by); infinite
  // for fewer than three.
  double closest_later_gap_m = std::numeric_limits<double>::infinity();
  double jerk_sum = 0;              // |d3p/dt3| in m/s^3 summed over joints and frames
  int jerk_samples = 0;
};

ClipPhysics measure_clip_physics(const MotionClip& clip);

struct PhysicsThresholds {
  double bone_drift_m = 0.001;
  double foot_slide_m_per_frame = 0.01;
  double ground_penetration_m = 0.02;
};

// The data set summary.
struct PhysicsReport {
  int clips = 0;
  int people = 0;
  long frames = 0;
  float fps = 30.0f;
  double bone_drift_mean_m = 0, bone_drift_max_m = 0;
  double foot_slide_m_per_frame = 0;  // mean over all contact frames
  long contact_frames = 0;
  double ground_penetration_mean_m = 0, ground_penetration_max_m = 0;  // per-clip deepest, mean and worst
  double interpenetration_mean_m = 0;  // mean per-frame deepest overlap over multi-person frames
  double interpenetration_max_m = 0;
  double deep_contact_fraction = 0;    // share of multi-person frames overlapping more than 5 cm
  // Over the clips of two or more people, the 5th percentile and the median
  // of each clip's closest trunk gap (what the generator's clearance is set by).
  int multi_person_clips = 0;
  double trunk_gap_p5_m = 0, trunk_gap_median_m = 0;
  // Over the clips of three or more people, the least and the 1st percentile
  // of each clip's closest gap between someone after the first two and anyone.
  int group_clips = 0;
  double later_gap_min_m = 0, later_gap_p1_m = 0;
  double jerk_mean = 0;                // m/s^3

  // Names the thresholds the data set exceeds (empty when it passes).
  std::vector<std::string> failures(const PhysicsThresholds& limits = {}) const;
  std::string to_json() const;
  std::string to_table() const;
};

PhysicsReport summarize_physics(const std::vector<MotionClip>& clips, int threads = 2,
                                const std::function<void(int, int)>& progress = {});

}  // namespace umf
