#include "umf/model/latent_stats.h"

namespace umf {

LatentStats LatentStats::compute(const torch::Tensor& latents) {
  auto flat = latents.reshape({-1, latents.size(-1)}).to(torch::kFloat64);
  auto mean = flat.mean(0);
  auto std = flat.std(0).clamp_min(1e-4);
  LatentStats s;
  for (int64_t i = 0; i < mean.size(0); ++i) {
    s.mean.push_back(static_cast<float>(mean[i].item<double>()));
    s.std.push_back(static_cast<float>(std[i].item<double>()));
  }
  return s;
}

torch::Tensor LatentStats::normalize(const torch::Tensor& z) const {
  auto m = torch::tensor(mean, z.options()), s = torch::tensor(std, z.options());
  return (z - m) / s;
}

torch::Tensor LatentStats::denormalize(const torch::Tensor& z) const {
  auto m = torch::tensor(mean, z.options()), s = torch::tensor(std, z.options());
  return z * s + m;
}

nlohmann::json LatentStats::to_json() const { return {{"mean", mean}, {"std", std}}; }

LatentStats LatentStats::from_json(const nlohmann::json& j) {
  if (j.is_null() || j.empty()) return {};
  LatentStats s;
  s.mean = j.at("mean").get<std::vector<float>>();
  s.std = j.at("std").get<std::vector<float>>();
  if (s.mean.size() != s.std.size()) throw nlohmann::json::other_error::create(501, "latent mean and std differ in size", &j);
  return s;
}

}  // namespace umf
