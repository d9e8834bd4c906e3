// How well a model file's motion VAE reconstructs real clips, in metres: the
// number the model card quotes and the first thing to look at when generated
// motion ignores the prompt (a VAE whose decoder ignores z makes every flow
// useless). Torch-free header.
#pragma once

#include <string>

#include "umf/core/motion_quality.h"

namespace umf {

struct VaeCheckOptions {
  std::string data;           // a HumanML3D- or InterHuman-layout folder
  std::string split = "test";
  int max_clips = 200;
  int threads = 0;            // 0 keeps torch's setting
};

struct VaeCheckReport {
  int clips = 0;
  double joint_error_m = 0.0;         // mean joint position error of encode -> decode
  double root_relative_error_m = 0.0; // the same with each frame's pelvis subtracted
  double root_error_m = 0.0;          // pelvis trajectory error
  double mean_pose_error_m = 0.0;     // baseline: the data set's mean frame for every frame
  double swapped_latent_error_m = 0.0;// each clip decoded from another clip's latent
  double bone_length_error_m = 0.0;   // mean |decoded - true| bone length
  // Gestures and jumps, by the prompt checks' criteria (samples/prompt_checks.py):
  // clips where a wrist is above its shoulder in more than 15% of the frames, or
  // the pelvis rises more than 10 cm above its start, and how many of their
  // reconstructions still do. A VAE that drops them makes the flows unable to
  // produce them, however well they are trained.
  int raised_hand_clips = 0, raised_hand_kept = 0;
  int pelvis_rise_clips = 0, pelvis_rise_kept = 0;
  // Mean rise of the jumping clips, real and reconstructed: shows a jump that is
  // flattened but not lost.
  double pelvis_rise_real_m = 0.0, pelvis_rise_decoded_m = 0.0;
  // Gait: clips whose pelvis ends more than 1 m from where it started. Mean
  // ankle lift (highest minus lowest ankle height, both ankles) and the share
  // of frames with a foot-contact flag on, real and reconstructed: a VAE that
  // flattens the steps makes walkers glide.
  int walking_clips = 0;
  double ankle_lift_real_m = 0.0, ankle_lift_decoded_m = 0.0;
  double foot_contact_real = 0.0, foot_contact_decoded = 0.0;
  // The same walking clips through umf/core/motion_quality.h, from positions:
  // real, decoded from the encoder's latent, and decoded from that latent
  // moved by noise of a quarter of its own spread (what a flow's small errors
  // do to the steps).
  MotionQuality walking_real, walking_decoded, walking_decoded_noisy;
  // Pairs (clips of two or more people; the first two, each encoded alone):
  // mean error of the distance between their pelvises, and the clips whose
  // right wrists come within 15 cm of each other (handshakes, pulls, passes)
  // with how many reconstructions still do and the closest approach.
  int pair_clips = 0;
  double pelvis_distance_error_m = 0.0;
  int hand_contact_clips = 0, hand_contact_kept = 0;
  double hand_contact_real_m = 0.0, hand_contact_decoded_m = 0.0;
  // Why a contact is missed, at the frame where the real wrists are closest
  // (mean over both people): the decoded right wrist's error relative to its
  // own pelvis (the arm's reach) and the decoded pelvis's error (the placement).
  double hand_contact_wrist_pose_error_m = 0.0, hand_contact_pelvis_error_m = 0.0;
  // Whether the reconstruction stands those pairs closer or further apart:
  // the closest distance between their pelvises over the clip, real and decoded.
  double hand_contact_pelvises_real_m = 0.0, hand_contact_pelvises_decoded_m = 0.0;
};

// Throws DataError for a bad model file or data folder, InvalidArgument when
// the split holds no clips.
VaeCheckReport check_vae(const std::string& model_path, const VaeCheckOptions& options);

}  // namespace umf
