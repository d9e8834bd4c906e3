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
  FeatureNorm norm = FeatureNorm::from(m.metadata.stats);
  auto mean_frame = norm.mean.view({1, 1, -1});

  VaeCheckReport r;
  torch::Tensor previous_mu;
  for (const auto& clip : clips) {
    const FloatArray& f = clip.people[0];
    const int64_t T = std::min<int64_t>(f.rows(), m.metadata.config.max_frames);
    auto x = torch::from_blob(const_cast<float*>(f.data.data()), {1, f.rows(), f.row_size()}).slice(1, 0, T).clone();
    auto mu = m.model->vae->encode(norm.normalize(x), {}).mu;
    auto decoded = norm.denormalize(m.model->vae->decode(mu, T));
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
    // The neighbour's latent decoded at this clip's length: as good as the
    // clip's own latent means the decoder ignores z.
    auto other = previous_mu.defined() ? previous_mu : mu;
    r.swapped_latent_error_m += mean_distance(positions(norm.denormalize(m.model->vae->decode(other, T))), q);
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
  return r;
}

}  // namespace umf
