// Per-channel mean and standard deviation of the VAE's latents over the
// training set. The flows work on normalised latents (unit scale, as flow
// matching from N(0, I) expects); generation maps samples back before
// decoding. Stored with the model.
#pragma once

#include <vector>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

namespace umf {

struct LatentStats {
  std::vector<float> mean, std;  // [r] each

  bool empty() const { return mean.empty(); }
  // latents: [N, p, r]; std floored at 1e-4.
  static LatentStats compute(const torch::Tensor& latents);
  torch::Tensor normalize(const torch::Tensor& z) const;    // [..., r]
  torch::Tensor denormalize(const torch::Tensor& z) const;  // [..., r]
  nlohmann::json to_json() const;
  // Throws nlohmann::json::exception on a malformed object.
  static LatentStats from_json(const nlohmann::json& j);
};

}  // namespace umf
