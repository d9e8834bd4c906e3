#include "umf/model/vae_check.h"

#include <algorithm>

#include <torch/torch.h>

#include "umf/core/datasets.h"
#include "umf/error.h"
#include "umf/model/model_file.h"
#include "umf/model/motion_vae.h"
#include "umf/retarget/skeleton.h"

namespace umf {

namespace {
// [B, T, 262] features -> [B, T, 22, 3] positions
torch::Tensor positions(const torch::Tensor& f) {
  return f.slice(2, kPositionsOffset, kPositionsOffset + 3 * kNumJoints).reshape({f.size(0), f.size(1), kNumJoints, 3});
}
double mean_distance(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).norm(2, -1).mean().item<double>(); }

constexpr double kRaisedHandShare = 0.15;  // of the frames
constexpr double kPelvisRise = 0.10;       // metres above the start
constexpr double kWalkingTravel = 1.0;     // metres between the first and last pelvis
constexpr double kHandContact = 0.15;      // metres between the right wrists

// pos: [1, T, 22, 3] -> the larger share of frames in which a wrist is above its shoulder
double raised_hand_share(const torch::Tensor& pos) {
  auto y = pos.select(3, 1)[0];  // [T, 22]
  auto above = [&](int wrist, int shoulder) { return y.select(1, wrist).gt(y.select(1, shoulder)).to(torch::kFloat).mean().item<double>(); };
  return std::max(above(kLeftWrist, kLeftShoulder), above(kRightWrist, kRightShoulder));
}
// pos: [1, T, 22, 3] -> highest pelvis height minus its median over the first 5 frames
double pelvis_rise(const torch::Tensor& pos) {
  auto y = pos.select(3, 1)[0].select(1, 0);  // [T]
  auto start = y.slice(0, 0, std::min<int64_t>(5, y.size(0))).median();
  return (y.max() - start).item<double>();
}
// pos: [1, T, 22, 3] -> horizontal distance of the last pelvis from the first
double pelvis_travel(const torch::Tensor& pos) {
  auto ground = pos[0].select(1, 0).index_select(1, torch::tensor({0, 2}, torch::kLong));  // [T, 2]
  return (ground[-1] - ground[0]).norm().item<double>();
}
// pos: [1, T, 22, 3] -> mean over both ankles of highest minus lowest height
double ankle_lift(const torch::Tensor& pos) {
  auto y = pos.select(3, 1)[0];  // [T, 22]
  auto lift = [&](int ankle) { return (y.select(1, ankle).max() - y.select(1, ankle).min()).item<double>(); };
  return 0.5 * (lift(kLeftAnkle) + lift(kRightAnkle));
}
// f: [1, T, 262] -> share of (frame, flag) entries with the foot-contact flag on
double contact_share(const torch::Tensor& f) {
  return f.slice(2, kContactsOffset, kFeatureDim).gt(0.5).to(torch::kFloat).mean().item<double>();
}
// a, b: [1, T, 22, 3] -> [T] distance between the two right wrists
torch::Tensor right_wrists_distance(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.select(2, kRightWrist) - b.select(2, kRightWrist)).norm(2, -1)[0];
}
// a, b: [1, T, 22, 3] -> [T] distance between the two pelvises
torch::Tensor pelvis_distance(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.select(2, 0) - b.select(2, 0)).norm(2, -1)[0];
}

// pos: [1, T, 22, 3] -> its motion quality
MotionQuality quality_of(const torch::Tensor& pos, float fps) {
  auto p = pos[0].contiguous();
  auto a = p.accessor<float, 3>();
  JointMotion m;
  m.fps = fps;
  m.frames.resize(p.size(0));
  for (int64_t t = 0; t < p.size(0); ++t)
    for (int j = 0; j < kNumJoints; ++j) m.frames[t][j] = {a[t][j][0], a[t][j][1], a[t][j][2]};
  return measure_motion_quality(m);
}
}  // namespace

VaeCheckReport check_vae(const std::string& model_path, const VaeCheckOptions& o) {
  if (o.threads > 0) torch::set_num_threads(o.threads);
  LoadedModel m = load_model(model_path);
  m.model->eval();
  torch::NoGradGuard no_grad;
  LoadOptions load;
  load.split = o.split;
  load.fps = m.metadata.config.fps;
  load.max_clips = o.max_clips;
  load.min_seconds = 1.0f;
  load.max_seconds = static_cast<float>(m.metadata.config.max_frames) / m.metadata.config.fps;
  auto clips = load_dataset(o.data, load);
  if (clips.empty()) throw InvalidArgument("no clips in split '" + o.split + "' of " + o.data);
  FeatureNorm norm = FeatureNorm::from(m.metadata.stats, m.metadata.config.root_relative_positions);
  auto mean_frame = norm.mean.view({1, 1, -1});

  VaeCheckReport r;
  torch::Tensor previous_mu;
  std::vector<MotionQuality> walking_real, walking_decoded, walking_noisy;
  auto noise = at::make_generator<at::CPUGeneratorImpl>(7);
  // One person's first T frames -> {features, reconstruction, latent mean}
  struct Reconstruction {
    torch::Tensor real, decoded, mu;
  };
  auto reconstruct = [&](const FloatArray& f, int64_t T) {
    auto x = torch::from_blob(const_cast<float*>(f.data.data()), {1, f.rows(), f.row_size()}).slice(1, 0, T).clone();
    auto mu = m.model->vae->encode(norm.normalize(x), {}).mu;
    return Reconstruction{x, norm.denormalize_in_place(m.model->vae->decode(mu, T)), mu};
  };
  for (const auto& clip : clips) {
    int64_t T = m.metadata.config.max_frames;
    for (const auto& person : clip.people) T = std::min<int64_t>(T, person.rows());
    const Reconstruction first = reconstruct(clip.people[0], T);
    const torch::Tensor& x = first.real;
    const torch::Tensor& mu = first.mu;
    const torch::Tensor& decoded = first.decoded;
    auto p = positions(decoded), q = positions(x);
    r.joint_error_m += mean_distance(p, q);
    auto rel = [](const torch::Tensor& t) { return t - t.slice(2, 0, 1); };
    r.root_relative_error_m += mean_distance(rel(p), rel(q));
    r.root_error_m += mean_distance(p.slice(2, 0, 1), q.slice(2, 0, 1));
    r.mean_pose_error_m += mean_distance(positions(mean_frame.expand_as(x)), q);
    double bone = 0.0;
    for (int j = 1; j < kNumJoints; ++j) {
      int parent = smpl_parents()[j];
      auto lp = (p.select(2, j) - p.select(2, parent)).norm(2, -1), lq = (q.select(2, j) - q.select(2, parent)).norm(2, -1);
      bone += (lp - lq).abs().mean().item<double>();
    }
    r.bone_length_error_m += bone / (kNumJoints - 1);
    if (raised_hand_share(q) > kRaisedHandShare) {
      ++r.raised_hand_clips;
      r.raised_hand_kept += raised_hand_share(p) > kRaisedHandShare;
    }
    if (const double rise = pelvis_rise(q); rise > kPelvisRise) {
      const double decoded_rise = pelvis_rise(p);
      ++r.pelvis_rise_clips;
      r.pelvis_rise_kept += decoded_rise > kPelvisRise;
      r.pelvis_rise_real_m += rise;
      r.pelvis_rise_decoded_m += decoded_rise;
    }
    if (pelvis_travel(q) > kWalkingTravel) {
      ++r.walking_clips;
      r.ankle_lift_real_m += ankle_lift(q);
      r.ankle_lift_decoded_m += ankle_lift(p);
      r.foot_contact_real += contact_share(x);
      r.foot_contact_decoded += contact_share(decoded);
      const float fps = m.metadata.config.fps;
      walking_real.push_back(quality_of(q, fps));
      walking_decoded.push_back(quality_of(p, fps));
      auto noisy = mu + 0.25 * mu.std() * torch::randn(mu.sizes(), noise);
      walking_noisy.push_back(quality_of(positions(norm.denormalize_in_place(m.model->vae->decode(noisy, T))), fps));
    }
    if (clip.people.size() >= 2) {
      const Reconstruction second = reconstruct(clip.people[1], T);
      auto p2 = positions(second.decoded), q2 = positions(second.real);
      ++r.pair_clips;
      r.pelvis_distance_error_m += (pelvis_distance(p, p2) - pelvis_distance(q, q2)).abs().mean().item<double>();
      const auto real_wrists = right_wrists_distance(q, q2);
      if (const double closest = real_wrists.min().item<double>(); closest < kHandContact) {
        const double decoded_closest = right_wrists_distance(p, p2).min().item<double>();
        ++r.hand_contact_clips;
        r.hand_contact_kept += decoded_closest < kHandContact;
        r.hand_contact_real_m += closest;
        r.hand_contact_decoded_m += decoded_closest;
        r.hand_contact_pelvises_real_m += pelvis_distance(q, q2).min().item<double>();
        r.hand_contact_pelvises_decoded_m += pelvis_distance(p, p2).min().item<double>();
        const int64_t t = real_wrists.argmin().item<int64_t>();
        for (const auto& [decoded_pos, real_pos] : {std::pair{p, q}, std::pair{p2, q2}}) {
          auto reach_error = rel(decoded_pos)[0][t][kRightWrist] - rel(real_pos)[0][t][kRightWrist];
          r.hand_contact_wrist_pose_error_m += 0.5 * reach_error.norm().item<double>();
          r.hand_contact_pelvis_error_m += 0.5 * (decoded_pos[0][t][0] - real_pos[0][t][0]).norm().item<double>();
        }
      }
    }
    // The neighbour's latent decoded at this clip's length: as good as the
    // clip's own latent means the decoder ignores z.
    auto other = previous_mu.defined() ? previous_mu : mu;
    r.swapped_latent_error_m += mean_distance(positions(norm.denormalize_in_place(m.model->vae->decode(other, T))), q);
    previous_mu = mu;
    ++r.clips;
  }
  for (double* v : {&r.joint_error_m, &r.root_relative_error_m, &r.root_error_m, &r.mean_pose_error_m,
                    &r.swapped_latent_error_m, &r.bone_length_error_m})
    *v /= r.clips;
  if (r.pelvis_rise_clips > 0) {
    r.pelvis_rise_real_m /= r.pelvis_rise_clips;
    r.pelvis_rise_decoded_m /= r.pelvis_rise_clips;
  }
  r.walking_real = summarize_motion_quality(walking_real).mean;
  r.walking_decoded = summarize_motion_quality(walking_decoded).mean;
  r.walking_decoded_noisy = summarize_motion_quality(walking_noisy).mean;
  if (r.walking_clips > 0)
    for (double* v : {&r.ankle_lift_real_m, &r.ankle_lift_decoded_m, &r.foot_contact_real, &r.foot_contact_decoded})
      *v /= r.walking_clips;
  if (r.pair_clips > 0) r.pelvis_distance_error_m /= r.pair_clips;
  if (r.hand_contact_clips > 0)
    for (double* v : {&r.hand_contact_real_m, &r.hand_contact_decoded_m, &r.hand_contact_wrist_pose_error_m,
                      &r.hand_contact_pelvis_error_m, &r.hand_contact_pelvises_real_m, &r.hand_contact_pelvises_decoded_m})
      *v /= r.hand_contact_clips;
  return r;
}

}  // namespace umf
