#include "umf/model/sflow.h"

#include "umf/core/error.h"
#include "umf/model/packed_linear.h"

namespace umf {

ContextAdapterImpl::ContextAdapterImpl(const UmfConfig& c) : max_agents(c.max_agents) {
  const int w = c.adapter_width;
  in = register_module("proj_in", torch::nn::Linear(c.latent_dim, w));
  token_pos = register_parameter("token_pos", torch::randn({c.latent_tokens, w}) * 0.02);
  agent_embed = register_module("agent_embed", torch::nn::Embedding(c.max_agents, w));
  stack = register_module("stack", TransformerStack(TransformerOptions{w, c.adapter_heads, 2 * w, 0.0, true},
                                                    c.adapter_layers));
  out = register_module("proj_out", torch::nn::Linear(w, c.latent_dim));
  torch::NoGradGuard no_grad;
  agent_embed->weight.normal_(0.0, 0.02);
  out->weight.zero_();
  out->bias.zero_();
}

torch::Tensor ContextAdapterImpl::forward(const torch::Tensor& prev) {
  // prev: [B, A, p, r] -> h: [B, A p, w]
  const int64_t B = prev.size(0), A = prev.size(1), p = prev.size(2), r = prev.size(3);
  if (A < 1 || A > max_agents)
    throw InvalidArgument("context adapter: " + std::to_string(A) + " previous agents, the model holds 1.." +
                          std::to_string(max_agents));
  auto agents = agent_embed->forward(torch::arange(A, torch::kLong)).view({1, A, 1, -1});
  auto h = linear(*in, prev) + token_pos.view({1, 1, p, -1}) + agents;
  h = stack->forward(h.reshape({B, A * p, -1}), {});
  auto refined = prev + linear(*out, h).view({B, A, p, r});
  return refined.mean(1);  // agent-wise mean pooling: [B, p, r]
}

SFlowImpl::SFlowImpl(const UmfConfig& c, FlowDenoiser shared)
    : config(c), level(c.sflow_share_pflow ? c.pyramid_stages - 1 : 0) {
  if (c.sflow_use_adapter) adapter = register_module("adapter", ContextAdapter(c));
  if (c.sflow_share_pflow) {
    if (!shared) throw InvalidArgument("S-Flow: the shared-transformer configuration needs P-Flow's denoiser");
    denoiser = shared;
  } else {
    denoiser = register_module("denoiser", FlowDenoiser(FlowDenoiserOptions::sflow(c)));
  }
}

torch::Tensor SFlowImpl::context(const torch::Tensor& prev) {
  // prev: [B, A, p, r] -> [B, p, r]
  TORCH_CHECK(prev.dim() == 4, "S-Flow: previous latents must be [B, A, p, r]");
  return adapter ? adapter->forward(prev) : prev.select(1, prev.size(1) - 1);
}

torch::Tensor SFlowImpl::context_tokens(const torch::Tensor& dataset, int64_t context_agents, bool group_scene) const {
  const bool group = context_agents >= 2 || (config.sflow_group_token_scene && group_scene);
  if (!config.sflow_group_token || !group) return dataset;
  return torch::full_like(dataset, config.num_datasets);
}

torch::Tensor SFlowImpl::reaction_start(const torch::Tensor& C, int64_t context_agents,
                                        c10::optional<at::Generator> gen) const {
  // For two or more earlier people C is the middle of the group; a start
  // without noise can only learn the average of the sides the next person
  // may take, which is close to not moving out of that middle at all.
  if (config.sflow_group_start_noise <= 0.0 || context_agents < 2) return C;
  return C + config.sflow_group_start_noise * torch::randn(C.sizes(), gen, torch::kFloat).to(C.dtype());
}

SFlowLoss SFlowImpl::training_loss(TextEncoder& text, const torch::Tensor& ids, const torch::Tensor& prev,
                                   const torch::Tensor& target, const torch::Tensor& dataset,
                                   c10::optional<at::Generator> gen, bool group_scene) {
  // prev: [B, A, p, r], target W: [B, p, r]; one t per sample shared by both paths.
  const int64_t B = target.size(0);
  auto cond = text->drop(text->forward(ids), config.text_dropout, gen);
  auto C = context(prev);
  const auto tokens = context_tokens(dataset, prev.size(1), group_scene);
  auto t = torch::rand({B}, gen, target.options());
  auto tb = t.view({B, 1, 1});
  const auto start = reaction_start(C, prev.size(1), gen);
  auto w_react = tb * target + (1.0 - tb) * start;  // eq. 13
  SFlowLoss l;
  if (config.sflow_context_recon) {
    auto eps = torch::randn(target.sizes(), gen, target.options());
    auto w_cont = tb * C + (1.0 - tb) * eps;  // eq. 15
    // Both paths in one batched forward.
    auto v = denoiser->forward(torch::cat({w_react, w_cont}), torch::cat({t, t}), torch::cat({tokens, tokens}),
                               cat_conditions(cond, cond), level);
    l.transformation = torch::mse_loss(v.slice(0, 0, B), target - start);    // eq. 14
    l.reconstruction = torch::mse_loss(v.slice(0, B, 2 * B), C - eps);   // eq. 16
  } else {
    l.transformation = torch::mse_loss(denoiser->forward(w_react, t, tokens, cond, level), target - start);
    l.reconstruction = torch::zeros({}, target.options());
  }
  l.total = l.transformation + config.lambda_recon * l.reconstruction;
  return l;
}

torch::Tensor SFlowImpl::sample(const torch::Tensor& prev, const TextCondition& cond_pair,
                                const torch::Tensor& dataset, const FlowSampleOptions& o, bool group_scene) {
  // prev: [B, A, p, r] -> W: [B, p, r]
  if (o.steps.size() != 1) throw InvalidArgument("S-Flow: one step budget (T_S) expected");
  auto C = context(prev);
  const int64_t B = C.size(0);
  const FlowPrefix prefix = sampling_prefix(denoiser, context_tokens(dataset, prev.size(1), group_scene), cond_pair);
  const bool guided = prefix.batch() != B && o.guidance != 1.0;
  const FlowPrefix conditional = prefix.batch() != B ? prefix.first(B) : prefix;
  // Guidance over the start of the path only (o.guided_until): what the
  // person does is settled early. Holding the last difference of the branches
  // over the rest keeps the wave that dropping guidance there loses, and each
  // later step runs half the rows (docs/RESULTS.md).
  torch::Tensor last_difference;  // c - u at the last evaluation of both branches
  VelocityField field = [&](const torch::Tensor& x, double t) {
    auto tb = torch::full({B}, t, x.options());
    torch::Tensor v;
    if (guided && (o.guides_both_branches(t) || !last_difference.defined())) {
      auto both = denoiser->forward(torch::cat({x, x}), torch::cat({tb, tb}), prefix, level);
      auto vc = both.slice(0, 0, B), vu = both.slice(0, B, 2 * B);
      last_difference = vc - vu;
      v = vu + o.guidance * last_difference;
    } else {
      v = denoiser->forward(x, tb, conditional, level);
      if (guided) v = v + (o.guidance - 1.0) * last_difference;
    }
    if (o.after_evaluation) o.after_evaluation();
    return v;
  };
  return integrate(o.method, field, reaction_start(C, prev.size(1), o.generator), 0.0, 1.0, o.steps[0]);
}

}  // namespace umf
