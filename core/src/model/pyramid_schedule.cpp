#include "umf/model/pyramid_schedule.h"

#include <cmath>

#include "umf/core/error.h"

namespace umf {

torch::Tensor grid_down(const torch::Tensor& z, int side) {
  // z: [B, side^2, r] -> [B, r, side, side] -> avg 2x2 -> [B, (side/2)^2, r]
  TORCH_CHECK(z.size(1) == side * side && side % 2 == 0, "grid_down: bad grid");
  const int64_t B = z.size(0), r = z.size(2);
  auto g = z.transpose(1, 2).reshape({B, r, side, side});
  g = torch::avg_pool2d(g, {2, 2});
  return g.reshape({B, r, (side / 2) * (side / 2)}).transpose(1, 2).contiguous();
}

torch::Tensor grid_up(const torch::Tensor& z, int side) {
  // z: [B, side^2, r] -> [B, side, side, r] -> repeat rows and columns -> [B, (2 side)^2, r]
  TORCH_CHECK(z.size(1) == side * side, "grid_up: bad grid");
  const int64_t B = z.size(0), r = z.size(2);
  auto g = z.reshape({B, side, side, r}).repeat_interleave(2, 1).repeat_interleave(2, 2);
  return g.reshape({B, 4 * side * side, r});
}

PyramidSchedule::PyramidSchedule(int stages, int full_side, double gamma)
    : stages_(stages), full_side_(full_side), gamma_(gamma) {
  if (stages < 1) throw InvalidArgument("pyramid: at least one stage");
  if (full_side % (1 << (stages - 1)) != 0)
    throw InvalidArgument("pyramid: grid side " + std::to_string(full_side) + " is not divisible by 2^(K-1)");
  if (!(gamma < 0.0 && gamma > -1.0 / 3.0)) throw InvalidArgument("pyramid: gamma must lie in (-1/3, 0)");
  start_.resize(stages);
  end_.resize(stages);
  scale_.assign(stages, 1.0);
  noise_.assign(stages, 0.0);
  start_[0] = 0.0;
  for (int k = 0; k < stages; ++k) end_[k] = static_cast<double>(k + 1) / stages;
  for (int k = 1; k < stages; ++k) {
    const double s = end_[k - 1];
    const double a = 1.0 / (std::sqrt(1.0 - 1.0 / gamma) * (1.0 - s) + s);
    scale_[k] = a;
    noise_[k] = a * (1.0 - s) / std::sqrt(-gamma);
    start_[k] = a * s;
  }
}

torch::Tensor PyramidSchedule::down_to(const torch::Tensor& full, int k) const {
  auto z = full;
  for (int side = full_side_; side > this->side(k); side /= 2) z = grid_down(z, side);
  return z;
}

torch::Tensor PyramidSchedule::noise_at(const torch::Tensor& eps_full, int k) const {
  return down_to(eps_full, k) * static_cast<double>(1 << (stages_ - 1 - k));
}

PyramidSchedule::Endpoints PyramidSchedule::endpoints(const torch::Tensor& z1, const torch::Tensor& eps_full,
                                                      int k) const {
  // z1, eps_full: [B, G^2, r] -> start, end: [B, tokens(k), r]
  auto eps = noise_at(eps_full, k);
  auto data_k = down_to(z1, k);
  const double s = start(k), e = end(k);
  auto coarse = k == 0 ? torch::zeros_like(data_k) : grid_up(down_to(z1, k - 1), side(k - 1));
  return {s * coarse + (1.0 - s) * eps, e * data_k + (1.0 - e) * eps};
}

torch::Tensor PyramidSchedule::interpolate(const Endpoints& e, const torch::Tensor& t_rescaled) {
  // t_rescaled: [B] -> [B, 1, 1]
  auto t = t_rescaled.view({-1, 1, 1}).to(e.end.dtype());
  return t * e.end + (1.0 - t) * e.start;
}

torch::Tensor PyramidSchedule::block_cholesky() const {
  auto sigma = torch::full({4, 4}, gamma_, torch::kDouble);
  sigma.fill_diagonal_(1.0);
  return torch::linalg_cholesky(sigma).to(torch::kFloat);
}

torch::Tensor PyramidSchedule::block_noise(int k, int64_t batch, int64_t channels,
                                           c10::optional<at::Generator> gen) const {
  // w: [B, side/2, side/2, r, 4] iid -> w L^T: cells of a block (row-major within the block)
  TORCH_CHECK(k >= 1, "block noise lives on a grid that was up-sampled");
  const int64_t half = side(k) / 2;
  auto w = torch::randn({batch, half, half, channels, 4}, gen, torch::kFloat);
  auto n = torch::matmul(w, block_cholesky().t());
  // [B, i, j, r, (di, dj)] -> [B, i, di, j, dj, r] -> [B, side^2, r]
  n = n.view({batch, half, half, channels, 2, 2}).permute({0, 1, 4, 2, 5, 3});
  return n.reshape({batch, 4 * half * half, channels});
}

torch::Tensor PyramidSchedule::jump(const torch::Tensor& z_end, int k, c10::optional<at::Generator> gen) const {
  // z_end: [B, tokens(k-1), r] -> [B, tokens(k), r]
  TORCH_CHECK(k >= 1 && k < stages_, "a jump goes into stage 1 .. K-1");
  auto up = grid_up(z_end, side(k - 1));
  return jump_scale(k) * up + jump_noise(k) * block_noise(k, z_end.size(0), z_end.size(2), gen).to(up.dtype());
}

}  // namespace umf
