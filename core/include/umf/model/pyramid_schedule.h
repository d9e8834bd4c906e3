// The P-Flow pyramid (paper section 4.2.1, eqs. 6-8 and 11) as pure tensor
// mathematics, no learned weights. Time runs from noise (t = 0) to data (t = 1).
//
// Stages are indexed k = 0 .. K-1 in the order they run: stage 0 is the
// coarsest grid (side G / 2^(K-1)), stage K-1 the full G x G token grid.
// Latents are [B, n, r] with the n = side^2 tokens of a grid in row-major order.
//
// Windows (the official code's rule): stage k nominally ends at e_k = (k+1)/K.
// The jump into stage k >= 1 maps the previous stage's end point z (at
// s = e_{k-1}) to  a Up(z) + b n  with
//     a = 1 / (sqrt(1 - 1/gamma) (1 - s) + s),   b = a (1 - s) / sqrt(-gamma),
// n drawn per 2 x 2 block from N(0, Sigma), Sigma = unit diagonal, gamma off
// the diagonal. Stage k then starts at s_k = a s. For K = 2, gamma = -0.2:
// stage 0 on [0, 0.5], a = 0.5798, b = 0.6482, stage 1 on [0.2899, 1].
//
// Noise at a coarser grid is 2^j Down^j(eps) of the one full-resolution draw
// eps, so it keeps unit variance; Down is a 2 x 2 average, Up is nearest.
#pragma once

#include <vector>

#include <torch/torch.h>

namespace umf {

// 2 x 2 average of a [B, side^2, r] grid -> [B, (side/2)^2, r].
torch::Tensor grid_down(const torch::Tensor& z, int side);
// Nearest up-sampling of a [B, side^2, r] grid -> [B, (2 side)^2, r].
torch::Tensor grid_up(const torch::Tensor& z, int side);

class PyramidSchedule {
 public:
  // full_side: side of the full token grid; it must be divisible by 2^(stages-1).
  PyramidSchedule(int stages, int full_side, double gamma);

  int stages() const { return stages_; }
  double gamma() const { return gamma_; }
  double start(int k) const { return start_.at(k); }   // s_k
  double end(int k) const { return end_.at(k); }       // e_k
  // Coefficients of the jump into stage k (k >= 1).
  double jump_scale(int k) const { return scale_.at(k); }  // a
  double jump_noise(int k) const { return noise_.at(k); }  // b
  int side(int k) const { return full_side_ >> (stages_ - 1 - k); }
  int tokens(int k) const { return side(k) * side(k); }

  // A full-resolution [B, G^2, r] latent brought to stage k's grid.
  torch::Tensor down_to(const torch::Tensor& full, int k) const;
  // The stage-k noise (unit variance) derived from one full-resolution draw.
  torch::Tensor noise_at(const torch::Tensor& eps_full, int k) const;

  struct Endpoints {
    torch::Tensor start;  // s_k Up(Down(z1)) + (1 - s_k) eps   at stage k's grid
    torch::Tensor end;    // e_k Down(z1) + (1 - e_k) eps       at stage k's grid
  };
  // z1, eps_full: [B, G^2, r]. The same eps serves both endpoints (eq. 6-7).
  Endpoints endpoints(const torch::Tensor& z1, const torch::Tensor& eps_full, int k) const;
  // z_t = t' end + (1 - t') start (eq. 8); t_rescaled: [B] in [0, 1].
  static torch::Tensor interpolate(const Endpoints& e, const torch::Tensor& t_rescaled);
  // Absolute time of a rescaled time t' in stage k.
  double absolute_time(int k, double t_rescaled) const { return start(k) + t_rescaled * (end(k) - start(k)); }

  // Cholesky factor L (lower) of the 4 x 4 block covariance: L L^T = Sigma.
  torch::Tensor block_cholesky() const;
  // Block-correlated noise on stage k's grid: [B, tokens(k), r], cells of a 2 x 2 block
  // correlated by gamma, blocks and channels independent.
  torch::Tensor block_noise(int k, int64_t batch, int64_t channels, c10::optional<at::Generator> gen = c10::nullopt) const;
  // Jump re-noise (eq. 11): z_end of stage k-1 -> start point of stage k.
  torch::Tensor jump(const torch::Tensor& z_end, int k, c10::optional<at::Generator> gen = c10::nullopt) const;

 private:
  int stages_, full_side_;
  double gamma_;
  std::vector<double> start_, end_, scale_, noise_;
};

}  // namespace umf
