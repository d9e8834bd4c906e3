#include "umf/model/motion_vae.h"

#include "umf/model/packed_linear.h"

#include "umf/core/error.h"
#include "umf/retarget/skeleton.h"

namespace umf {

namespace {
// The pelvis columns each row of FeatureNorm::pelvis_shift subtracts.
constexpr int64_t kPelvisColumns[4] = {kPositionsOffset, kPositionsOffset + 2, kVelocitiesOffset, kVelocitiesOffset + 2};

// x: [..., 262] -> the pelvis's four horizontal columns times their shift rows, summed: [..., 262]
torch::Tensor pelvis_offsets(const torch::Tensor& x, const torch::Tensor& shift) {
  auto pelvis = x.index_select(-1, torch::tensor({kPelvisColumns[0], kPelvisColumns[1], kPelvisColumns[2],
                                                  kPelvisColumns[3]}));  // [..., 4]
  return torch::matmul(pelvis, shift);
}
}  // namespace

FeatureNorm FeatureNorm::from(const NormalizationStats& stats, bool root_relative) {
  if (stats.mean.size() != stats.std.size() || stats.mean.empty())
    throw InvalidArgument("normalisation statistics: mean and std must be non-empty and of equal size");
  FeatureNorm n{torch::tensor(stats.mean, torch::kFloat), torch::tensor(stats.std, torch::kFloat), {}};
  if (!root_relative) return n;
  if (stats.mean.size() != static_cast<size_t>(kFeatureDim))
    throw InvalidArgument("root-relative normalisation needs 262-d statistics");
  n.pelvis_shift = torch::zeros({4, kFeatureDim});
  for (int j = 1; j < kNumJoints; ++j) {
    n.pelvis_shift[0][kPositionsOffset + 3 * j] = 1.0f;
    n.pelvis_shift[1][kPositionsOffset + 3 * j + 2] = 1.0f;
    n.pelvis_shift[2][kVelocitiesOffset + 3 * j] = 1.0f;
    n.pelvis_shift[3][kVelocitiesOffset + 3 * j + 2] = 1.0f;
  }
  return n;
}

torch::Tensor FeatureNorm::denormalize(const torch::Tensor& x) const {
  auto y = x * std + mean;
  if (!pelvis_shift.defined()) return y;
  return y + pelvis_offsets(y, pelvis_shift.to(y.dtype()));
}

torch::Tensor FeatureNorm::denormalize_in_place(torch::Tensor x) const {
  if (!pelvis_shift.defined()) return x.mul_(std).add_(mean);
  x.mul_(std).add_(mean);
  return x.add_(pelvis_offsets(x, pelvis_shift.to(x.dtype())));  // the pelvis columns themselves shift by 0
}

torch::Tensor FeatureNorm::normalize(const torch::Tensor& x) const {
  if (!pelvis_shift.defined()) return (x - mean) / std;
  return (x - pelvis_offsets(x, pelvis_shift.to(x.dtype())) - mean) / std;
}

FeatureNorm FeatureNorm::identity(int dim) { return {torch::zeros({dim}), torch::ones({dim})}; }

namespace {
int64_t patches(int64_t frames, int patch) { return (frames + patch - 1) / patch; }
}  // namespace

MotionVaeImpl::MotionVaeImpl(const UmfConfig& c)
    : tokens(c.latent_tokens), max_frames(c.max_frames), patch(c.vae_frame_patch) {
  const int h = c.vae_hidden;
  const int64_t max_patches = patches(max_frames, patch);
  skel_embed = register_module("skel_embed", torch::nn::Linear(c.feature_dim * patch, h));
  dist_tokens = register_parameter("dist_tokens", torch::randn({2 * tokens, h}) * 0.02);
  enc_pos = register_parameter("enc_pos", torch::randn({2 * tokens + max_patches, h}) * 0.02);
  TransformerOptions o{h, c.vae_heads, c.vae_ff, c.vae_dropout, c.vae_norm_first};
  encoder = register_module("encoder", SkipTransformer(o, c.vae_layers));
  adapter_in = register_module("adapter_in", torch::nn::Linear(h, c.latent_dim));
  adapter_out = register_module("adapter_out", torch::nn::Linear(c.latent_dim, h));
  dec_pos = register_parameter("dec_pos", torch::randn({tokens + max_patches, h}) * 0.02);
  decoder = register_module("decoder", SkipTransformer(o, c.vae_layers));
  final = register_module("final", torch::nn::Linear(h, c.feature_dim * patch));
}

namespace {
void check_frames(int64_t T, int max_frames) {
  if (T < 1 || T > max_frames)
    throw InvalidArgument("motion VAE: " + std::to_string(T) + " frames, the model holds 1.." +
                          std::to_string(max_frames));
}
torch::Tensor with_prefix(const torch::Tensor& valid, int64_t B, int64_t prefix, int64_t T) {
  if (!valid.defined()) return {};
  return torch::cat({torch::ones({B, prefix}, torch::kBool), valid.to(torch::kBool).view({B, T})}, 1);
}
// Frame mask [B, T] -> token mask [B, ceil(T / patch)]: a token is real when any of its frames is.
torch::Tensor patch_valid(const torch::Tensor& valid, int64_t B, int64_t T, int patch) {
  if (!valid.defined() || patch == 1) return valid;
  const int64_t n = patches(T, patch);
  auto padded = torch::zeros({B, n * patch}, torch::kBool);
  padded.slice(1, 0, T).copy_(valid.to(torch::kBool).view({B, T}));
  return padded.view({B, n, patch}).any(-1);
}
}  // namespace

VaeEncoding MotionVaeImpl::encode(const torch::Tensor& x, const torch::Tensor& valid) {
  // x: [B, T, 262] -> frames grouped by `patch`: [B, n, patch * 262] -> seq: [B, 2p + n, h]
  const int64_t B = x.size(0), T = x.size(1), D = x.size(2), n = patches(T, patch);
  check_frames(T, max_frames);
  auto grouped = x;
  if (patch > 1) {
    grouped = torch::zeros({B, n * patch, D}, x.options());
    grouped.slice(1, 0, T).copy_(valid.defined() ? x * valid.to(x.dtype()).view({B, T, 1}) : x);
    grouped = grouped.view({B, n, patch * D});
  }
  auto seq = torch::cat({dist_tokens.unsqueeze(0).expand({B, -1, -1}), linear(*skel_embed, grouped)}, 1);
  seq = seq + enc_pos.slice(0, 0, 2 * tokens + n).unsqueeze(0);
  seq = encoder->forward(seq, with_prefix(patch_valid(valid, B, T, patch), B, 2 * tokens, n));
  // dist: [B, 2p, h] -> [B, 2p, r]
  // fp32 even under bf16 autocast: the KL term and the latents need the precision.
  auto dist = linear(*adapter_in, seq.slice(1, 0, 2 * tokens)).to(torch::kFloat);
  // The log-variance starts far below 0: with unit posterior noise at
  // initialisation the decoder learns to ignore z before the encoder can shrink
  // it (posterior collapse); a small initial noise keeps z informative.
  return {dist.slice(1, 0, tokens), dist.slice(1, tokens, 2 * tokens) + kInitialLogVariance};
}

torch::Tensor MotionVaeImpl::reparameterize(const VaeEncoding& e, c10::optional<at::Generator> gen) {
  // mu, logvar: [B, p, r]
  auto eps = torch::randn(e.mu.sizes(), gen, e.mu.options());
  return e.mu + torch::exp(0.5 * e.logvar) * eps;
}

torch::Tensor MotionVaeImpl::decode(const torch::Tensor& z, int64_t frames, const torch::Tensor& valid) {
  // z: [B, p, r] -> seq: [B, p + n, h] -> [B, n, patch * 262] -> out: [B, T, 262]
  const int64_t B = z.size(0), h = dec_pos.size(1), n = patches(frames, patch);
  check_frames(frames, max_frames);
  TORCH_CHECK(z.dim() == 3 && z.size(1) == tokens, "VAE decode: z must be [B, p, r]");
  auto queries = torch::zeros({B, n, h}, z.options());
  auto seq = torch::cat({linear(*adapter_out, z), queries}, 1) + dec_pos.slice(0, 0, tokens + n).unsqueeze(0);
  seq = decoder->forward(seq, with_prefix(patch_valid(valid, B, frames, patch), B, tokens, n));
  auto out = linear(*final, seq.slice(1, tokens, tokens + n)).to(torch::kFloat);  // fp32 under bf16 autocast too
  if (patch == 1) return out;
  return out.reshape({B, n * patch, out.size(2) / patch}).slice(1, 0, frames);
}

VaeOutput MotionVaeImpl::forward(const torch::Tensor& x, const torch::Tensor& valid, c10::optional<at::Generator> gen) {
  // x: [B, T, 262] -> recon [B, T, 262], z [B, p, r]
  auto e = encode(x, valid);
  auto z = is_training() ? reparameterize(e, gen) : e.mu;
  return {decode(z, x.size(1), valid), e.mu, e.logvar, z};
}

namespace {
// Mean of `v` over the entries where `w` (broadcastable) is 1; 0 when there are none.
torch::Tensor masked_mean(const torch::Tensor& v, const torch::Tensor& w) {
  auto weights = w.expand_as(v);
  return (v * weights).sum() / weights.sum().clamp_min(1.0);
}
torch::Tensor bone_lengths(const torch::Tensor& pos) {
  // pos: [B, T, 22, 3] -> [B, T, 21]
  static const torch::Tensor parents = [] {
    std::vector<int64_t> p(smpl_parents().begin() + 1, smpl_parents().end());
    return torch::tensor(p, torch::kLong);
  }();
  auto child = pos.slice(2, 1, kNumJoints);
  auto parent = pos.index_select(2, parents);
  return (child - parent).pow(2).sum(-1).add(1e-12).sqrt();
}
}  // namespace

VaeLosses vae_loss(const VaeOutput& out, const torch::Tensor& x, const torch::Tensor& valid, const FeatureNorm& norm,
                   const UmfConfig& c) {
  // x, out.recon: [B, T, 262]; frame weights w: [B, T, 1]
  const int64_t B = x.size(0), T = x.size(1);
  auto w = valid.defined() ? valid.to(x.dtype()).view({B, T, 1}) : torch::ones({B, T, 1}, x.options());
  VaeLosses l;
  l.reconstruction = masked_mean(torch::smooth_l1_loss(out.recon, x, at::Reduction::None), w);
  l.kl = -0.5 * torch::mean(1.0 + out.logvar - out.mu.pow(2) - out.logvar.exp());

  auto pred = norm.denormalize(out.recon), target = norm.denormalize(x);
  auto pos = pred.slice(2, kPositionsOffset, kPositionsOffset + 66).view({B, T, kNumJoints, 3});
  auto vel = pred.slice(2, kVelocitiesOffset, kVelocitiesOffset + 66).view({B, T, kNumJoints, 3});
  auto target_pos = target.slice(2, kPositionsOffset, kPositionsOffset + 66).view({B, T, kNumJoints, 3});
  // Row t holds the velocity from frame t to t+1: pairs of valid frames only. [B, T-1, 1, 1]
  auto pair_w = (w.slice(1, 0, T - 1) * w.slice(1, 1, T)).view({B, T - 1, 1, 1});
  auto dpos = pos.slice(1, 1, T) - pos.slice(1, 0, T - 1);  // [B, T-1, 22, 3]
  l.velocity = masked_mean((dpos - vel.slice(1, 0, T - 1)).abs(), pair_w);

  // Foot joints in contact order (left ankle, left foot, right ankle, right foot).
  auto feet = torch::tensor({int64_t{kLeftAnkle}, int64_t{kLeftFoot}, int64_t{kRightAnkle}, int64_t{kRightFoot}});
  auto contact = target.slice(2, kContactsOffset, kContactsOffset + 4).slice(1, 0, T - 1).gt(0.5).to(x.dtype());
  auto foot_speed = dpos.index_select(2, feet).abs().sum(-1);  // [B, T-1, 4]
  l.foot_contact = masked_mean(foot_speed, contact * pair_w.view({B, T - 1, 1}));

  l.bone_length = masked_mean((bone_lengths(pos) - bone_lengths(target_pos)).abs(), w);
  // The reconstruction weighs each feature by its spread over the corpus, and
  // global positions spread over metres of travel: an arm held out 40 cm costs
  // it little. This term measures the pose itself (the pelvis row is 0).
  auto pelvis = pos.slice(2, 0, 1), target_pelvis = target_pos.slice(2, 0, 1);
  l.pose = masked_mean(((pos - pelvis) - (target_pos - target_pelvis)).abs(), w.view({B, T, 1, 1}));
  l.total = l.reconstruction + c.lambda_kl * l.kl + c.lambda_velocity * l.velocity + c.lambda_foot * l.foot_contact +
            c.lambda_bone * l.bone_length + c.lambda_pose * l.pose;
  return l;
}

}  // namespace umf
