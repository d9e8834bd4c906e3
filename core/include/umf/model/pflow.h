// P-Flow, the pyramid motion flow (paper section 4.2.1): one denoiser for all
// stages; training picks a stage, builds its endpoints from one shared noise
// draw (eqs. 6-8) and regresses end - start (eq. 9); sampling integrates each
// stage (eq. 10) and re-noises at every jump (eq. 11).
//
// Checkpoint names: denoiser.*
#pragma once

#include <functional>

#include <vector>

#include <torch/torch.h>

#include "umf/model/flow_denoiser.h"
#include "umf/model/pyramid_schedule.h"
#include "umf/model/samplers.h"
#include "umf/model/text_encoder.h"

namespace umf {

struct PFlowLoss {
  torch::Tensor loss;  // eq. 9, mean squared error
  int stage = 0;
};

struct FlowSampleOptions {
  std::vector<int> steps;      // per stage, lowest resolution first (P-Flow), or {T_S} (S-Flow)
  double guidance = 3.0;       // 1 = conditional branch only
  // S-Flow: both guidance branches are evaluated only before this time of the
  // path (in [0, 1]); later evaluations run the conditional branch alone and
  // add the guidance difference c - u last evaluated. 1: every evaluation guided.
  double guided_until = 1.0;
  // Whether an evaluation at time t comes before guided_until; a time that
  // reaches it only up to rounding counts as past it.
  bool guides_both_branches(double t) const { return t < guided_until - 1e-9; }
  Integrator method = Integrator::kEuler;
  c10::optional<at::Generator> generator;
  // Called after every evaluation of the velocity field (progress; cancel by throwing).
  std::function<void()> after_evaluation;
};

struct PFlowImpl : torch::nn::Module {
  explicit PFlowImpl(const UmfConfig& config);

  // One training step's loss. ids: [B, L] prompt ids (dropped to the empty prompt
  // with probability config.text_dropout); z1: [B, p, r] data latents;
  // dataset: [B] int64. stage < 0 picks a stage uniformly at random.
  PFlowLoss training_loss(TextEncoder& text, const torch::Tensor& ids, const torch::Tensor& z1,
                          const torch::Tensor& dataset, int stage = -1,
                          c10::optional<at::Generator> gen = c10::nullopt);

  // Noise -> latent [B, p, r]. cond_pair: cat_conditions(cond, uncond) (2B samples)
  // when options.guidance != 1, else the B conditional samples alone.
  torch::Tensor sample(const TextCondition& cond_pair, const torch::Tensor& dataset, const FlowSampleOptions& options);

  UmfConfig config;
  PyramidSchedule schedule;
  FlowDenoiser denoiser{nullptr};
};
TORCH_MODULE(PFlow);

// What a sampling pass gives the denoiser at every step (shared by P-Flow and
// S-Flow): the prefix of the B samples of `dataset`, or of 2B, conditional
// then unconditional, when cond_pair holds both.
FlowPrefix sampling_prefix(FlowDenoiser& denoiser, const torch::Tensor& dataset, const TextCondition& cond_pair);

// Velocity of a denoiser with or without guidance: guided when the prefix
// holds both branches (2B samples for the B of z) and guidance is not 1; at 1
// only the conditional branch is evaluated.
torch::Tensor denoiser_velocity(FlowDenoiser& denoiser, const torch::Tensor& z, double t, const FlowPrefix& prefix,
                                double guidance, int level);

}  // namespace umf
