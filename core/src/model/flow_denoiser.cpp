#include "umf/model/flow_denoiser.h"

#include <cmath>

#include "umf/model/packed_linear.h"

namespace umf {

FlowDenoiserOptions FlowDenoiserOptions::pflow(const UmfConfig& c) {
  FlowDenoiserOptions o;
  o.width = c.flow_width;
  o.layers = c.pflow_layers;
  o.heads = c.flow_heads;
  o.ff = c.flow_ff;
  o.dropout = c.flow_dropout;
  o.latent_dim = c.latent_dim;
  o.text_width = c.text_width;
  o.text_max_len = c.text_max_len;
  o.text_tokens = c.flow_text_tokens;
  o.num_datasets = c.num_datasets;
  o.full_side = c.grid_side();
  o.levels = c.pyramid_stages;
  return o;
}

FlowDenoiserOptions FlowDenoiserOptions::sflow(const UmfConfig& c) {
  FlowDenoiserOptions o = pflow(c);
  o.layers = c.sflow_layers;
  o.levels = 1;
  if (c.sflow_group_token) o.num_datasets = c.num_datasets + 1;
  return o;
}

namespace {

// f log-spaced in [1e-4, 1], dim / 2 of them.
torch::Tensor frequencies(int dim) {
  const int half = dim / 2;
  return torch::exp(-std::log(10000.0) * torch::arange(half, torch::kFloat) / half);
}

// Sinusoidal features of t in [0, 1], scaled by 1000 as diffusion models do:
// t: [B] -> [B, dim] = [cos(1000 t f), sin(1000 t f)]
torch::Tensor timestep_features(const torch::Tensor& t, const torch::Tensor& freqs) {
  auto args = (t.to(torch::kFloat) * 1000.0).unsqueeze(1) * freqs.unsqueeze(0);
  return torch::cat({torch::cos(args), torch::sin(args)}, 1);
}

}  // namespace

FlowDenoiserImpl::FlowDenoiserImpl(const FlowDenoiserOptions& o) : options(o) {
  const int w = o.width;
  time_mlp = register_module("time_mlp", torch::nn::Sequential(torch::nn::Linear(w, w), torch::nn::SiLU(),
                                                               torch::nn::Linear(w, w)));
  dataset_embed = register_module("dataset_embed", torch::nn::Embedding(o.num_datasets, w));
  pooled_proj = register_module("pooled_proj", torch::nn::Linear(o.text_width, w));
  if (o.text_tokens) text_proj = register_module("text_proj", torch::nn::Linear(o.text_width, w));
  latent_in = register_module("latent_in", torch::nn::Linear(o.latent_dim, w));
  prefix_pos = register_parameter("prefix_pos", torch::randn({3 + (o.text_tokens ? o.text_max_len : 0), w}) * 0.02);
  for (int l = 0; l < o.levels; ++l) {
    const int side = o.full_side >> (o.levels - 1 - l);
    latent_pos.push_back(register_parameter("latent_pos_" + std::to_string(l), torch::randn({side * side, w}) * 0.02));
  }
  stack = register_module("stack", TransformerStack(TransformerOptions{w, o.heads, o.ff, o.dropout, true}, o.layers));
  out = register_module("out", torch::nn::Linear(w, o.latent_dim));
  time_frequencies_ = frequencies(w);
  torch::NoGradGuard no_grad;
  out->weight.zero_();
  out->bias.zero_();
}

FlowPrefix FlowDenoiserImpl::prefix(const torch::Tensor& dataset, const TextCondition& cond) {
  // dataset: [B], cond.tokens: [B, L, dt], cond.pooled: [B, dt] -> tokens [B, 2 (+ L), w]
  const int64_t B = dataset.size(0);
  const int64_t L = options.text_tokens ? cond.tokens.size(1) : 0;
  TORCH_CHECK(L <= options.text_max_len && cond.batch() == B, "flow denoiser: text condition does not fit");
  FlowPrefix p;
  p.tokens = torch::stack({dataset_embed->forward(dataset), linear(*pooled_proj, cond.pooled)}, 1);
  if (options.text_tokens) {
    p.tokens = torch::cat({p.tokens, text_proj->forward(cond.tokens)}, 1);  // [B, 2 + L, w]
    p.valid = torch::cat({torch::ones({B, 3}, torch::kBool), cond.valid}, 1);  // latent tokens appended per level
  }
  p.tokens = p.tokens + prefix_pos.slice(0, 1, 3 + L).unsqueeze(0);
  return p;
}

torch::Tensor FlowDenoiserImpl::forward(const torch::Tensor& z, const torch::Tensor& t, const torch::Tensor& dataset,
                                        const TextCondition& cond, int level) {
  return forward(z, t, prefix(dataset, cond), level);
}

torch::Tensor FlowDenoiserImpl::forward(const torch::Tensor& z, const torch::Tensor& t, const FlowPrefix& prefix,
                                        int level) {
  // z: [B, n, r], t: [B] -> sequence [time, data set, pooled text, (text), latent]: [B, 3 (+ L) + n, w]
  TORCH_CHECK(level >= 0 && level < options.levels, "flow denoiser: no resolution level ", level);
  const int64_t B = z.size(0), n = z.size(1), head = 1 + prefix.tokens.size(1);
  TORCH_CHECK(n == latent_pos[level].size(0), "flow denoiser: ", n, " tokens at level ", level);
  TORCH_CHECK(prefix.batch() == B, "flow denoiser: the prefix is for ", prefix.batch(), " samples, not ", B);
  // time_mlp is Linear, SiLU, Linear, run layer by layer so that both use the packed weights.
  auto& time_in = *time_mlp->ptr(0)->as<torch::nn::Linear>();
  auto& time_out = *time_mlp->ptr(2)->as<torch::nn::Linear>();
  auto time = linear(time_out, torch::silu(linear(time_in, timestep_features(t, time_frequencies_))));
  auto latent = linear(*latent_in, z) + latent_pos[level].unsqueeze(0);  // [B, n, w]
  auto seq = torch::cat({(time + prefix_pos[0]).unsqueeze(1), prefix.tokens, latent}, 1);
  // Without text tokens every token is real: no key mask is needed.
  torch::Tensor valid;
  if (prefix.valid.defined()) valid = torch::cat({prefix.valid, torch::ones({B, n}, torch::kBool)}, 1);
  return linear(*out, stack->forward(seq, valid).slice(1, head, head + n)).to(torch::kFloat);  // [B, n, r]
}

torch::Tensor FlowDenoiserImpl::guided(const torch::Tensor& z, const torch::Tensor& t, const torch::Tensor& dataset,
                                       const TextCondition& cond_pair, double scale, int level) {
  return guided(z, t, prefix(torch::cat({dataset, dataset}), cond_pair), scale, level);
}

torch::Tensor FlowDenoiserImpl::guided(const torch::Tensor& z, const torch::Tensor& t, const FlowPrefix& prefix_pair,
                                       double scale, int level) {
  // z: [B, n, r]; prefix_pair: 2B samples (conditional first) -> [B, n, r]
  const int64_t B = z.size(0);
  TORCH_CHECK(prefix_pair.batch() == 2 * B, "guidance needs the conditional and unconditional text stacked");
  auto v = forward(torch::cat({z, z}), torch::cat({t, t}), prefix_pair, level);
  auto vc = v.slice(0, 0, B), vu = v.slice(0, B, 2 * B);
  return vu + scale * (vc - vu);
}

}  // namespace umf
