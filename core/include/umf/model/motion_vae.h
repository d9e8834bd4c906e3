// The multi-token motion VAE (paper section 4.1, DESIGN section 5): 262-d
// frames -> Linear -> hidden; encoder sequence [p mu tokens, p logvar tokens,
// T frames] + learned positions through a skip transformer; latent adapter
// hidden -> r; reparameterisation; decoder sequence [p latent tokens (r ->
// hidden), T zero queries] + learned positions through a skip transformer,
// read at the query positions, Linear hidden -> 262.
//
// Checkpoint names: skel_embed, dist_tokens, enc_pos, encoder.*, adapter_in,
// adapter_out, dec_pos, decoder.*, final.
#pragma once

#include <torch/torch.h>

#include "umf/core/features.h"
#include "umf/model/model_config.h"
#include "umf/model/transformer.h"

namespace umf {

// Per-dimension normalisation statistics as tensors ([262] each), and, for a
// model with UmfConfig::root_relative_positions, the root-relative view
// (umf/core/features.h, to_root_relative) folded in: normalize() takes global
// 262-d rows, denormalize() gives them back.
struct FeatureNorm {
  torch::Tensor mean, std;
  // [4, 262] 0/1 rows: the columns from which the pelvis's x position, z
  // position, x velocity and z velocity are subtracted; undefined for the
  // global layout.
  torch::Tensor pelvis_shift;
  static FeatureNorm from(const NormalizationStats& stats, bool root_relative = false);
  static FeatureNorm identity(int dim);
  torch::Tensor denormalize(const torch::Tensor& x) const;
  // In x itself after scaling, for a tensor nothing else holds (a decoder's
  // output): a second tensor the size of a group's motion is fresh memory
  // from the system on every call, and its page faults cost 8 ms for ten people.
  torch::Tensor denormalize_in_place(torch::Tensor x) const;
  torch::Tensor normalize(const torch::Tensor& x) const;
};

struct VaeEncoding {
  torch::Tensor mu, logvar;  // [B, p, r] each
};

struct VaeOutput {
  torch::Tensor recon;  // [B, T, 262] normalised features
  torch::Tensor mu, logvar, z;  // [B, p, r]
};

// Added to the encoder's raw log-variance output (posterior std e^-3 at initialisation).
constexpr double kInitialLogVariance = -6.0;

struct MotionVaeImpl : torch::nn::Module {
  explicit MotionVaeImpl(const UmfConfig& config);

  // x: [B, T, 262] normalised; valid: [B, T] bool (true = real frame) or undefined.
  VaeEncoding encode(const torch::Tensor& x, const torch::Tensor& valid);
  // mu + exp(logvar / 2) * N(0, I)
  static torch::Tensor reparameterize(const VaeEncoding& e, c10::optional<at::Generator> gen = c10::nullopt);
  // z: [B, p, r] -> [B, frames, 262]; valid: [B, frames] or undefined.
  torch::Tensor decode(const torch::Tensor& z, int64_t frames, const torch::Tensor& valid = {});
  // Encode, sample z (the mean when not training), decode.
  VaeOutput forward(const torch::Tensor& x, const torch::Tensor& valid, c10::optional<at::Generator> gen = c10::nullopt);

  int tokens, max_frames, patch;  // patch: frames per encoder/decoder token
  torch::nn::Linear skel_embed{nullptr}, adapter_in{nullptr}, adapter_out{nullptr}, final{nullptr};
  torch::Tensor dist_tokens, enc_pos, dec_pos;
  SkipTransformer encoder{nullptr}, decoder{nullptr};
};
TORCH_MODULE(MotionVae);

// Each term of the VAE loss (eq. 5), unweighted, plus the weighted total.
struct VaeLosses {
  torch::Tensor reconstruction;  // SmoothL1 on normalised features, valid frames
  torch::Tensor kl;              // KL(q(z|x) || N(0, I)), mean over latent entries
  torch::Tensor velocity;        // L1 between position differences and the velocity block (metres)
  torch::Tensor foot_contact;    // L1 foot-joint speed where the target's contacts say planted (metres)
  torch::Tensor bone_length;     // L1 between decoded and target bone lengths (metres)
  torch::Tensor pose;            // L1 between decoded and target joints relative to the pelvis (metres)
  torch::Tensor total;
};

// out: the VAE's output for target x ([B, T, 262], normalised), valid [B, T] or undefined.
// The geometric terms are computed on de-normalised values.
VaeLosses vae_loss(const VaeOutput& out, const torch::Tensor& x, const torch::Tensor& valid, const FeatureNorm& norm,
                   const UmfConfig& config);

}  // namespace umf
