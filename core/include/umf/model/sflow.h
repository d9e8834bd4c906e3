// S-Flow, the semi-noise motion flow (paper section 4.2.2): the context
// adapter turns all previously generated latents into one context C (eq. 12);
// training follows the reaction path C -> W (eqs. 13-14) and the context
// reconstruction path noise -> C (eqs. 15-16) with one shared t; sampling
// integrates from C (eq. 17).
//
// Checkpoint names: adapter.{proj_in,token_pos,agent_embed,stack.*,proj_out}, denoiser.*
// (absent when the transformer is shared with P-Flow).
#pragma once

#include <torch/torch.h>

#include "umf/model/flow_denoiser.h"
#include "umf/model/pflow.h"
#include "umf/model/text_encoder.h"

namespace umf {

// TranEnc over the latents of agents 1..A: a transformer encoder over their
// A p tokens (token position + agent index embeddings), a residual Linear back
// to r, then the agent-wise mean -> [B, p, r]. The output layer starts at zero,
// so an untrained adapter gives the mean of the previous latents.
struct ContextAdapterImpl : torch::nn::Module {
  explicit ContextAdapterImpl(const UmfConfig& config);
  // prev: [B, A, p, r] -> C: [B, p, r]
  torch::Tensor forward(const torch::Tensor& prev);

  int max_agents;
  torch::nn::Linear in{nullptr}, out{nullptr};
  torch::Tensor token_pos;
  torch::nn::Embedding agent_embed{nullptr};
  TransformerStack stack{nullptr};
};
TORCH_MODULE(ContextAdapter);

struct SFlowLoss {
  torch::Tensor transformation;  // L_trans (eq. 14)
  torch::Tensor reconstruction;  // L_recon (eq. 16); 0 when the path is switched off
  torch::Tensor total;           // L_trans + lambda L_recon
};

struct SFlowImpl : torch::nn::Module {
  // shared: P-Flow's denoiser when config.sflow_share_pflow (it is then not
  // registered here, so it is saved once, with P-Flow).
  SFlowImpl(const UmfConfig& config, FlowDenoiser shared = nullptr);

  // prev: [B, A, p, r] -> C: [B, p, r] (the last agent's latent without the adapter).
  torch::Tensor context(const torch::Tensor& prev);

  // The data-set tokens S-Flow sees for a context of `context_agents` people:
  // `dataset` itself, or the group token (num_datasets) from two people on
  // when config.sflow_group_token is set, and with
  // config.sflow_group_token_scene for any person of a `group_scene` (one
  // of three or more people).
  torch::Tensor context_tokens(const torch::Tensor& dataset, int64_t context_agents, bool group_scene = false) const;

  // Where the reaction path starts: C itself, or from two earlier people on
  // C plus noise of standard deviation config.sflow_group_start_noise.
  torch::Tensor reaction_start(const torch::Tensor& C, int64_t context_agents,
                               c10::optional<at::Generator> gen) const;

  // ids: [B, L]; prev: [B, A, p, r] earlier agents; target: [B, p, r] the reaction W.
  SFlowLoss training_loss(TextEncoder& text, const torch::Tensor& ids, const torch::Tensor& prev,
                          const torch::Tensor& target, const torch::Tensor& dataset,
                          c10::optional<at::Generator> gen = c10::nullopt, bool group_scene = false);

  // C -> W with options.steps = {T_S}; cond_pair as for PFlow::sample.
  torch::Tensor sample(const torch::Tensor& prev, const TextCondition& cond_pair, const torch::Tensor& dataset,
                       const FlowSampleOptions& options, bool group_scene = false);

  UmfConfig config;
  int level;  // resolution level of the denoiser that holds full-resolution latents
  ContextAdapter adapter{nullptr};
  FlowDenoiser denoiser{nullptr};
};
TORCH_MODULE(SFlow);

}  // namespace umf
