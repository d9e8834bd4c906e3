// Shared helpers of the model tests: a tiny configuration and seeding.
#pragma once

#include <torch/torch.h>

#include "umf/model/model_config.h"

namespace umf::test {

// A model small enough to train in seconds: 2 x 2 latent grid (K = 2 gives a
// 1 x 1 first stage), r = 4, widths 16-32.
inline UmfConfig tiny_config() {
  UmfConfig c;
  c.max_frames = 40;
  c.vae_hidden = 16;
  c.vae_layers = 3;
  c.vae_heads = 2;
  c.vae_ff = 32;
  c.vae_dropout = 0.0;
  c.latent_tokens = 4;
  c.latent_dim = 4;
  c.vocab_size = 64;
  c.text_width = 16;
  c.text_layers = 1;
  c.text_heads = 2;
  c.text_ff = 32;
  c.text_max_len = 12;
  c.flow_width = 32;
  c.pflow_layers = 2;
  c.sflow_layers = 2;
  c.flow_heads = 2;
  c.flow_ff = 64;
  c.adapter_width = 16;
  c.adapter_heads = 2;
  c.pflow_steps = {10, 10};
  return c;
}

inline double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

}  // namespace umf::test
