// The flow transformer shared by every P-Flow stage (and, with its own
// weights, by S-Flow): one pre-norm transformer over
//   [time embedding, data-set token, pooled text token, (text tokens), latent tokens]
// with learned positions (one table per pyramid resolution for the latent
// tokens); the velocity is read from the latent positions, Linear to r.
// The text tokens are optional (UmfConfig::flow_text_tokens): without them
// the fixed prefix is 3 tokens, so the 4 low-resolution latent tokens make a
// sequence of 7 against 19 at full resolution.
//
// Checkpoint names: time_mlp.{0,2}, dataset_embed, pooled_proj, text_proj
// (with text tokens only), latent_in, prefix_pos, latent_pos_<level>, stack.*, out.
#pragma once

#include <torch/torch.h>

#include "umf/model/model_config.h"
#include "umf/model/text_encoder.h"
#include "umf/model/transformer.h"

namespace umf {

struct FlowDenoiserOptions {
  int width = 256, layers = 7, heads = 4, ff = 512;
  double dropout = 0.0;
  int latent_dim = 32;
  int text_width = 256, text_max_len = 32;
  bool text_tokens = false;  // feed every text token, not only the pooled one
  int num_datasets = 2;
  int full_side = 4;  // side of the full-resolution token grid
  int levels = 2;     // resolutions: level l has side full_side / 2^(levels-1-l)

  static FlowDenoiserOptions pflow(const UmfConfig& c);
  static FlowDenoiserOptions sflow(const UmfConfig& c);
};


// The tokens after the time embedding, with their positions: the data-set
// token, the pooled text token and (with text tokens) the text, for a batch
// of samples. They stay the same over a sampling pass, so a sampler makes
// them once instead of at every step.
struct FlowPrefix {
  torch::Tensor tokens;  // [B, 2 + L, w]
  torch::Tensor valid;   // [B, 2 + L + n] bool with text tokens (n latent tokens follow), else undefined
  int64_t batch() const { return tokens.size(0); }
  // The first B samples: the conditional branch of a prefix that holds both.
  FlowPrefix first(int64_t B) const {
    return {tokens.slice(0, 0, B), valid.defined() ? valid.slice(0, 0, B) : valid};
  }
};

struct FlowDenoiserImpl : torch::nn::Module {
  explicit FlowDenoiserImpl(const FlowDenoiserOptions& options);

  // dataset: [B] int64; cond: text of B samples.
  FlowPrefix prefix(const torch::Tensor& dataset, const TextCondition& cond);

  // z: [B, n, r] at resolution `level` (n = side^2); t: [B] absolute time;
  // dataset: [B] int64; cond: text of B samples -> velocity [B, n, r].
  torch::Tensor forward(const torch::Tensor& z, const torch::Tensor& t, const torch::Tensor& dataset,
                        const TextCondition& cond, int level);
  torch::Tensor forward(const torch::Tensor& z, const torch::Tensor& t, const FlowPrefix& prefix, int level);

  // Classifier-free guidance in one batched forward: the conditional and the
  // unconditional branch stacked along the batch, u + scale (c - u).
  // cond_pair: cat_conditions(cond, uncond) of 2B samples; prefix_pair:
  // prefix(cat(dataset, dataset), cond_pair).
  torch::Tensor guided(const torch::Tensor& z, const torch::Tensor& t, const torch::Tensor& dataset,
                       const TextCondition& cond_pair, double scale, int level);
  torch::Tensor guided(const torch::Tensor& z, const torch::Tensor& t, const FlowPrefix& prefix_pair, double scale,
                       int level);

  FlowDenoiserOptions options;
  torch::nn::Sequential time_mlp{nullptr};
  torch::nn::Embedding dataset_embed{nullptr};
  torch::nn::Linear pooled_proj{nullptr}, text_proj{nullptr}, latent_in{nullptr}, out{nullptr};
  torch::Tensor prefix_pos;
  std::vector<torch::Tensor> latent_pos;
  TransformerStack stack{nullptr};

 private:
  torch::Tensor time_frequencies_;  // of the time embedding's sinusoids, made once (not a weight)
};
TORCH_MODULE(FlowDenoiser);

}  // namespace umf
