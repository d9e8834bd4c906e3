#include "umf/model/pflow.h"

#include "umf/core/error.h"

namespace umf {

PFlowImpl::PFlowImpl(const UmfConfig& c) : config(c), schedule(c.pyramid_stages, c.grid_side(), c.gamma) {
  denoiser = register_module("denoiser", FlowDenoiser(FlowDenoiserOptions::pflow(c)));
}

PFlowLoss PFlowImpl::training_loss(TextEncoder& text, const torch::Tensor& ids, const torch::Tensor& z1,
                                   const torch::Tensor& dataset, int stage, c10::optional<at::Generator> gen) {
  // z1: [B, p, r]
  const int64_t B = z1.size(0);
  if (stage < 0) stage = static_cast<int>(torch::randint(schedule.stages(), {1}, gen, torch::kLong).item<int64_t>());
  TORCH_CHECK(stage < schedule.stages(), "P-Flow: no stage ", stage);
  auto cond = text->drop(text->forward(ids), config.text_dropout, gen);
  auto eps = torch::randn(z1.sizes(), gen, z1.options());
  auto ends = schedule.endpoints(z1, eps, stage);                      // [B, n_k, r] each
  auto t_rescaled = torch::rand({B}, gen, z1.options());
  auto z_t = PyramidSchedule::interpolate(ends, t_rescaled);
  auto t = schedule.start(stage) + t_rescaled * (schedule.end(stage) - schedule.start(stage));
  auto v = denoiser->forward(z_t, t, dataset, cond, stage);
  return {torch::mse_loss(v, ends.end - ends.start), stage};
}

FlowPrefix sampling_prefix(FlowDenoiser& denoiser, const torch::Tensor& dataset, const TextCondition& cond_pair) {
  if (cond_pair.batch() == dataset.size(0)) return denoiser->prefix(dataset, cond_pair);
  return denoiser->prefix(torch::cat({dataset, dataset}), cond_pair);
}

torch::Tensor denoiser_velocity(FlowDenoiser& denoiser, const torch::Tensor& z, double t, const FlowPrefix& prefix,
                                double guidance, int level) {
  auto tb = torch::full({z.size(0)}, t, z.options());
  if (prefix.batch() != z.size(0)) {
    if (guidance == 1.0) return denoiser->forward(z, tb, prefix.first(z.size(0)), level);
    return denoiser->guided(z, tb, prefix, guidance, level);
  }
  TORCH_CHECK(guidance == 1.0, "guidance needs the conditional and unconditional text stacked");
  return denoiser->forward(z, tb, prefix, level);
}

torch::Tensor PFlowImpl::sample(const TextCondition& cond_pair, const torch::Tensor& dataset,
                                const FlowSampleOptions& o) {
  // -> [B, p, r]; B = dataset.size(0)
  const int K = schedule.stages();
  if (static_cast<int>(o.steps.size()) != K)
    throw InvalidArgument("P-Flow: " + std::to_string(o.steps.size()) + " step budgets for " + std::to_string(K) +
                          " pyramid stages");
  const int64_t B = dataset.size(0), r = config.latent_dim;
  const FlowPrefix prefix = sampling_prefix(denoiser, dataset, cond_pair);
  bool full_resolution_only = K > 1;
  for (int k = 0; k + 1 < K; ++k) full_resolution_only = full_resolution_only && o.steps[k] == 0;
  if (full_resolution_only) {
    // Budgets like 0,50: no pyramid, the full-resolution stage integrated from
    // pure noise over all of [0, 1] (the comparison of the paper's Table 4).
    const int k = K - 1;
    auto z = torch::randn({B, schedule.tokens(k), r}, o.generator, torch::kFloat);
    VelocityField field = [&](const torch::Tensor& x, double t) {
      // The stage was trained on d z / d t' over its window; rescale to absolute time.
      auto v = denoiser_velocity(denoiser, x, t, prefix, o.guidance, k) / (schedule.end(k) - schedule.start(k));
      if (o.after_evaluation) o.after_evaluation();
      return v;
    };
    return integrate(o.method, field, z, 0.0, 1.0, o.steps[k]);
  }
  for (int k = 0; k < K; ++k)
    if (o.steps[k] < 1) throw InvalidArgument("P-Flow: every pyramid stage needs at least one step");
  auto z = torch::randn({B, schedule.tokens(0), r}, o.generator, torch::kFloat);
  for (int k = 0; k < K; ++k) {
    if (k > 0) z = schedule.jump(z, k, o.generator);
    const double s = schedule.start(k), e = schedule.end(k);
    // The network predicts d z / d t' (t' rescaled to [0, 1] in the stage); it sees absolute t.
    VelocityField field = [&](const torch::Tensor& x, double tr) {
      auto v = denoiser_velocity(denoiser, x, s + tr * (e - s), prefix, o.guidance, k);
      if (o.after_evaluation) o.after_evaluation();
      return v;
    };
    z = integrate(o.method, field, z, 0.0, 1.0, o.steps[k]);
  }
  return z;
}

}  // namespace umf
