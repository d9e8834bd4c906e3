// Keeps generated people out of each other. A model trained on few scenes
// places later agents too close to earlier ones (see docs/RESULTS.md); this
// step shifts whole agents horizontally, smoothly over time, until the
// trunk, shoulder-girdle and leg capsules of any two bodies keep the
// clearance between them. Arms and hands are left free so that handshakes
// and hugs keep their contact. Shifts are horizontal only,
// so feet stay on the ground; every joint of an agent moves together, so the
// pose and the bone lengths are unchanged. A shift that changes while a foot
// is planted slides that foot; the solver's foot locking (foot_lock.h) pins
// it again when rotations are solved for export.
//
// People are placed one after another, in the order they were generated: the
// second against the first (the two share each move), every later one alone
// against all placed before it. Each stretch of contact is resolved by a
// step aside in one direction (the contacts' own unless it runs into someone
// else); a person such steps do not place within a few iterations, inside a
// crowd, is moved by one offset for the whole clip instead.
#pragma once

#include "umf/retarget/scene.h"

namespace umf {

struct SeparationOptions {
  // Least gap kept between the capsules of two people. 5 cm: only 5% of the
  // corpus's pairs come closer than 4.4 cm at their closest (median 57 cm,
  // `umf data check`), so it leaves the data's contact alone and stops
  // generated people from standing pressed together.
  float clearance_m = 0.05f;
  // Least gap kept between anyone after the first two agents and everyone
  // else. In the corpus's group scenes only the first two ever touch (a
  // handshake the others walk up to); everyone after them stays 11 cm or more
  // from everyone, and 20 cm or more in 99% of the scenes (`umf data check
  // CORPUS/groups`). A model places those later people too close, so they
  // keep 20 cm, and only the later of the two is moved: the people already
  // placed, and their contact, stay as generated.
  float later_agent_clearance_m = 0.20f;
  float smoothing_seconds = 0.25f; // sigma of the Gaussian the shifts are smoothed with over time (each
                                   // push first held for 2 sigma either side, so contacts get all of it)
  int max_iterations = 40;         // per person placed
  float tolerance_m = 0.005f;      // done once nobody comes closer than the clearance by more than this
  // Threads that look for the pairs' contacts (0: one per core). The result
  // is the same for any number.
  int threads = 0;
  // Measure the report's overlap_before_m (left 0 otherwise): as much work as
  // a tenth of keeping ten people apart, for a figure only reports read.
  bool measure_overlap_before = true;
};

struct SeparationReport {
  double overlap_before_m = 0.0;  // deepest trunk/leg overlap between two people, before (if measured)
  double overlap_after_m = 0.0;   // and after
  double largest_shift_m = 0.0;   // largest horizontal shift given to any agent at any frame
  int iterations = 0;             // the most any one person needed
  bool converged = false;         // no two people closer than the clearance, within the tolerance
};

// Deepest overlap between the trunk and leg capsules of two poses (0 when apart).
double trunk_overlap(const JointPositions& a, const JointPositions& b);

// Closest distance between those capsules of two poses: the gap the
// clearance is measured against, negative (minus the overlap) when they overlap.
double trunk_gap(const JointPositions& a, const JointPositions& b);

// Shifts the agents of `scene` in place. Scenes of one agent are unchanged.
// Throws DataError for a scene validate_scene rejects (agents of unequal length).
SeparationReport separate_agents(Scene& scene, const SeparationOptions& options = {});

}  // namespace umf
