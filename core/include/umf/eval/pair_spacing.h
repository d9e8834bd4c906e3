// How near two people come to each other, which the evaluator's embeddings
// barely see: a pair generated chest to chest for "two friends shake hands"
// still retrieves its caption. Compared between real pairs and the pairs
// generated for their captions, split by whether the real pair's hands meet.
//
// Torch-free header.
#pragma once

#include <vector>

#include "umf/retarget/kinematics.h"

namespace umf {

// Hands of two people "meet" when a wrist of one comes this close to a
// wrist of the other (the prompt checks' handshake threshold).
constexpr double kHandsMeetM = 0.15;

struct PairCloseness {
  double closest_pelvises_m = 0.0;  // horizontal pelvis distance, closest over frames
  double closest_wrists_m = 0.0;    // any wrist of one to any wrist of the other, closest over frames
};
// Throws InvalidArgument for motions of unequal or zero length.
PairCloseness pair_closeness(const JointMotion& a, const JointMotion& b);

// The spacing columns of `umf eval` for scenes of two people. `touching[i]`
// says whether the real pair that scene i was generated for has hands that
// meet; real scenes are passed with their own closeness for that.
struct PairSpacing {
  double median_closest_pelvises_m = 0.0;           // all scenes
  double median_closest_pelvises_touching_m = 0.0;  // scenes whose real pair touches (NaN if none)
  double hands_meet_touching = 0.0;                 // share of those whose hands meet (NaN if none)
  double hands_meet_other = 0.0;                    // share of the other scenes whose hands meet (NaN if none)
};
// Throws InvalidArgument when the sizes differ or there are no scenes.
PairSpacing pair_spacing(const std::vector<PairCloseness>& scenes, const std::vector<bool>& touching);

}  // namespace umf
