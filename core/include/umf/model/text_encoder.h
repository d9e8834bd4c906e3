// The project's own text encoder: word embeddings + learned positions, a small
// pre-norm transformer, token features [B, L, d] and a feature pooled at the
// EOS token (as CLIP does). A learned "empty prompt" (one null token and a
// null pooled feature) is the unconditional branch of classifier-free guidance.
//
// Checkpoint names: embed, pos, stack.*, pool, null_token, null_pooled.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "umf/model/model_config.h"
#include "umf/model/transformer.h"
#include "umf/model/vocabulary.h"

namespace umf {

// What the flow denoisers are conditioned on.
struct TextCondition {
  torch::Tensor tokens;  // [B, L, d]
  torch::Tensor valid;   // [B, L] bool, true for real tokens
  torch::Tensor pooled;  // [B, d]
  int64_t batch() const { return tokens.size(0); }
};

// Stacks conditions along the batch, padding the shorter token sequences.
TextCondition cat_conditions(const TextCondition& a, const TextCondition& b);

// Pads encoded prompts into a [B, L] id tensor (L = longest prompt).
torch::Tensor batch_token_ids(const std::vector<std::vector<int64_t>>& ids);

struct TextEncoderImpl : torch::nn::Module {
  explicit TextEncoderImpl(const UmfConfig& config);

  // ids: [B, L] int64 (BOS ... EOS, PAD after) -> tokens [B, L, d], pooled [B, d]
  TextCondition forward(const torch::Tensor& ids);
  // The learned empty prompt for B samples: tokens [B, 1, d], pooled [B, d].
  TextCondition empty(int64_t batch);
  // Replaces each sample's condition by the empty prompt with probability p.
  TextCondition drop(const TextCondition& cond, double p, c10::optional<at::Generator> gen = c10::nullopt);

  int width, max_len;
  torch::nn::Embedding embed{nullptr};
  torch::Tensor pos, null_token, null_pooled;
  TransformerStack stack{nullptr};
  torch::nn::Linear pool{nullptr};
};
TORCH_MODULE(TextEncoder);

}  // namespace umf
