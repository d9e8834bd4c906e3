#include "umf/model/short_sequence_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include <ATen/Parallel.h>

namespace umf {
namespace {

// Below this many multiply-adds a call stays on the calling thread: waking
// the pool costs more than one scene's attention (2 x 4 heads of 19 tokens
// is 0.37 M).
constexpr int64_t kSerialMultiplyAdds = int64_t{1} << 21;
// Lanes of the softmax's sums: one AVX2 register of floats. They are added
// in this many lanes in the AVX-512 version too, so that it gives the AVX2
// version's bits.
constexpr int64_t kLanes = 8;
// Lanes of the two products on CPUs with AVX-512: one register of floats.
constexpr int64_t kWideLanes = 16;
// Query rows a product's block of sums covers.
constexpr int64_t kRows = 8;

int64_t padded(int64_t n, int64_t lanes = kLanes) { return (n + lanes - 1) / lanes * lanes; }

// Eight floats in one register (AVX2; two SSE registers on older CPUs), and
// sixteen (AVX-512), with ints of the same widths.
typedef float Lanes __attribute__((vector_size(kLanes * sizeof(float))));
typedef int32_t IntLanes __attribute__((vector_size(kLanes * sizeof(int32_t))));
typedef float WideLanes __attribute__((vector_size(kWideLanes * sizeof(float))));
typedef int32_t WideIntLanes __attribute__((vector_size(kWideLanes * sizeof(int32_t))));

// x[0..lanes of V) = e^x for x <= 0 (softmax after subtracting the largest
// score), within 2 ulp (1.2 at worst over (-87, 0], 0.9 with fused
// multiply-add; 0 from -87 down): e^x = 2^n e^f, n the nearest whole number
// to x / ln 2 (adding and taking away 1.5 2^23 leaves no fraction), 2^n put
// straight into the exponent bits, and e^f for |f| <= ln 2 / 2 by its Taylor
// series to degree 7 (error below 1e-8). Each lane on its own: the same bits
// in any width. In place, as vectors passed by value would change the
// calling convention between the CPUs' versions below.
template <typename V, typename IntV>
inline __attribute__((always_inline)) void exp_non_positive(float* x) {
  V v;
  std::memcpy(&v, x, sizeof v);
  // Below -87 (also -infinity, masked keys) e^x is 0 in floats; clamped first
  // so that the bits below stay a valid power, then chosen without a branch.
  const V lowest = V{} - 87.0f;
  const V clamped = v > lowest ? v : lowest;
  const V whole = (clamped * 1.44269504f + 12582912.0f) - 12582912.0f;
  // f = x - whole ln 2, with ln 2 in two parts so that whole * the first is exact (Cody and Waite).
  const V f = clamped - whole * 0.693145752f - whole * 1.42860677e-6f;
  V p = V{} + 1.0f / 5040.0f;
  p = p * f + 1.0f / 720.0f;
  p = p * f + 1.0f / 120.0f;
  p = p * f + 1.0f / 24.0f;
  p = p * f + 1.0f / 6.0f;
  p = p * f + 0.5f;
  p = p * f + 1.0f;
  p = p * f + 1.0f;
  const V scale = reinterpret_cast<V>((__builtin_convertvector(whole, IntV) + 127) << 23);
  const V e = v > lowest ? p * scale : V{};
  std::memcpy(x, &e, sizeof e);
}

// One head of one sequence, as two small matrix products around a softmax:
// scores = Q K^T, then y = W V. Each product keeps kRows x (lanes of V) sums
// in registers, one per output element, and streams the head's channels, or
// keys, through them: each sum is added in the same order in any width.
// queries [Lq, dh] and keys_t [dh, Lp] are the head's q and k copied out,
// zero past L; scores: [Lq, Lp]; key_bias: [Lp], 0 for a key attended to;
// Lp is L rounded up to the lanes of V. dh must be a multiple of them.
template <typename V, typename IntV>
inline __attribute__((always_inline)) void attend_one_head_in(const float* __restrict qkv,
                                                             const bool* __restrict key_valid, int64_t L, int64_t d,
                                                             int64_t dh, float scale, float* __restrict queries,
                                                             float* __restrict keys_t, float* __restrict scores,
                                                             float* __restrict key_bias, float* __restrict y) {
  constexpr int64_t lanes = sizeof(V) / sizeof(float);
  const int64_t row = 3 * d, Lp = padded(L, lanes), Lq = (L + kRows - 1) / kRows * kRows;
  std::fill(queries, queries + Lq * dh, 0.0f);
  std::fill(keys_t, keys_t + dh * Lp, 0.0f);
  for (int64_t j = 0; j < L; ++j) {
    std::copy(qkv + j * row, qkv + j * row + dh, queries + j * dh);
    const float* k = qkv + j * row + d;
    for (int64_t c = 0; c < dh; ++c) keys_t[c * Lp + j] = k[c];
  }
  for (int64_t j = 0; j < Lp; ++j)
    key_bias[j] = j < L && (!key_valid || key_valid[j]) ? 0.0f : -std::numeric_limits<float>::infinity();
  for (int64_t i0 = 0; i0 < Lq; i0 += kRows)
    for (int64_t j0 = 0; j0 < Lp; j0 += lanes) {
      V sums[kRows] = {};
      for (int64_t c = 0; c < dh; ++c) {
        V k;
        std::memcpy(&k, keys_t + c * Lp + j0, sizeof k);
        for (int64_t r = 0; r < kRows; ++r) sums[r] += queries[(i0 + r) * dh + c] * k;
      }
      // Masked keys, and the padding past L, get -infinity: a weight of 0.
      V mask;
      std::memcpy(&mask, key_bias + j0, sizeof mask);
      for (int64_t r = 0; r < kRows; ++r) {
        const V scaled = sums[r] * scale + mask;
        std::memcpy(scores + (i0 + r) * Lp + j0, &scaled, sizeof scaled);
      }
    }
  for (int64_t i = 0; i < L; ++i) {
    float* s = scores + i * Lp;
    V v, highest = V{} - std::numeric_limits<float>::infinity();
    for (int64_t j0 = 0; j0 < Lp; j0 += lanes) {
      std::memcpy(&v, s + j0, sizeof v);
      highest = v > highest ? v : highest;
    }
    float top = highest[0];
    for (int64_t k = 1; k < lanes; ++k) top = std::max(top, highest[k]);
    for (int64_t j0 = 0; j0 < Lp; j0 += lanes) {
      std::memcpy(&v, s + j0, sizeof v);
      v -= top;
      std::memcpy(s + j0, &v, sizeof v);
      exp_non_positive<V, IntV>(s + j0);
    }
    // The weights' total in kLanes lanes whatever the width (the padding adds zeros).
    Lanes part, total{};
    for (int64_t j0 = 0; j0 < Lp; j0 += kLanes) {
      std::memcpy(&part, s + j0, sizeof part);
      total += part;
    }
    float sum = 0.0f;
    for (int64_t k = 0; k < kLanes; ++k) sum += total[k];
    const float inv = 1.0f / sum;
    for (int64_t j = 0; j < Lp; ++j) s[j] *= inv;
  }
  for (int64_t i0 = 0; i0 < L; i0 += kRows) {
    const int64_t rows = std::min(kRows, L - i0);
    for (int64_t c0 = 0; c0 < dh; c0 += lanes) {
      V sums[kRows] = {};
      for (int64_t j = 0; j < L; ++j) {
        V v;
        std::memcpy(&v, qkv + j * row + 2 * d + c0, sizeof v);
        for (int64_t r = 0; r < kRows; ++r) sums[r] += scores[(i0 + r) * Lp + j] * v;
      }
      for (int64_t r = 0; r < rows; ++r) std::memcpy(y + (i0 + r) * d + c0, &sums[r], sizeof sums[r]);
    }
  }
}

// The head in eight lanes: built for x86-64-v3 (AVX2 with fused multiply-add) and for baseline x86-64.
__attribute__((target_clones("arch=x86-64-v3", "default"))) void attend_one_head(
    const float* __restrict qkv, const bool* __restrict key_valid, int64_t L, int64_t d, int64_t dh, float scale,
    float* __restrict queries, float* __restrict keys_t, float* __restrict scores, float* __restrict key_bias,
    float* __restrict y) {
  attend_one_head_in<Lanes, IntLanes>(qkv, key_valid, L, d, dh, scale, queries, keys_t, scores, key_bias, y);
}

// The head in sixteen lanes, for x86-64-v4 (AVX-512): the same bits as the
// eight-lane head with fused multiply-add, in half the instructions.
__attribute__((target("arch=x86-64-v4"))) void attend_one_head_wide(
    const float* __restrict qkv, const bool* __restrict key_valid, int64_t L, int64_t d, int64_t dh, float scale,
    float* __restrict queries, float* __restrict keys_t, float* __restrict scores, float* __restrict key_bias,
    float* __restrict y) {
  attend_one_head_in<WideLanes, WideIntLanes>(qkv, key_valid, L, d, dh, scale, queries, keys_t, scores, key_bias,
                                              y);
}

// The sum of n floats in 16 lanes (two registers), the lanes added in double.
inline double lane_sum(const float* x, int64_t n, float shift) {
  float lanes[2 * kLanes] = {};
  int64_t c = 0;
  for (; c + 2 * kLanes <= n; c += 2 * kLanes)
    for (int64_t k = 0; k < 2 * kLanes; ++k) lanes[k] += x[c + k] - shift;
  double total = 0.0;
  for (; c < n; ++c) total += x[c] - shift;
  for (float lane : lanes) total += lane;
  return total;
}

inline double lane_square_sum(const float* x, int64_t n, float shift) {
  float lanes[2 * kLanes] = {};
  int64_t c = 0;
  for (; c + 2 * kLanes <= n; c += 2 * kLanes)
    for (int64_t k = 0; k < 2 * kLanes; ++k) lanes[k] += (x[c + k] - shift) * (x[c + k] - shift);
  double total = 0.0;
  for (; c < n; ++c) total += (x[c] - shift) * (x[c] - shift);
  for (float lane : lanes) total += lane;
  return total;
}

}  // namespace

bool attention_has_wide_lanes() {
  static const bool avx512 = __builtin_cpu_supports("x86-64-v4");
  return avx512;
}

void attend_short_sequences(const float* qkv, const bool* key_valid, int64_t B, int64_t L, int64_t H, int64_t dh,
                            float* y, bool wide_lanes) {
  if (dh % kLanes != 0) throw std::invalid_argument("attend_short_sequences: head width not a multiple of 8");
  const int64_t d = H * dh;
  const float scale = 1.0f / std::sqrt(static_cast<float>(dh));
  // Sixteen lanes need AVX-512, and more than eight keys to be worth their padding.
  const bool wide = wide_lanes && attention_has_wide_lanes() && dh % kWideLanes == 0 && L > kLanes;
  auto heads = [&](int64_t begin, int64_t end) {
    const int64_t Lq = (L + kRows - 1) / kRows * kRows, Lp = padded(L, wide ? kWideLanes : kLanes);
    std::vector<float> queries(static_cast<size_t>(Lq * dh)), keys_t(static_cast<size_t>(dh * Lp)),
        scores(static_cast<size_t>(Lq * Lp)), key_bias(static_cast<size_t>(Lp));
    for (int64_t unit = begin; unit < end; ++unit) {
      const int64_t b = unit / H, h = unit % H;
      // Head h of sequence b: its q, k and v start h * dh into their thirds of each row.
      (wide ? attend_one_head_wide : attend_one_head)(qkv + b * L * 3 * d + h * dh,
                                                      key_valid ? key_valid + b * L : nullptr, L, d, dh, scale,
                                                      queries.data(), keys_t.data(), scores.data(), key_bias.data(),
                                                      y + b * L * d + h * dh);
    }
  };
  if (B * H * L * L * dh < kSerialMultiplyAdds) heads(0, B * H);
  else at::parallel_for(0, B * H, 1, heads);
}

__attribute__((target_clones("arch=x86-64-v3", "default"))) void layer_norm_rows(const float* x, const float* gamma,
                                                                        const float* beta, int64_t rows,
                                                                        int64_t width, double eps, float* y) {
  for (int64_t r = 0; r < rows; ++r) {
    const float* in = x + r * width;
    float* out = y + r * width;
    // The spread is summed around the mean, as a second pass.
    const float mean = static_cast<float>(lane_sum(in, width, 0.0f) / static_cast<double>(width));
    const double variance = lane_square_sum(in, width, mean) / static_cast<double>(width);
    const float inv = static_cast<float>(1.0 / std::sqrt(variance + eps));
    for (int64_t c = 0; c < width; ++c) out[c] = (in[c] - mean) * inv * gamma[c] + beta[c];
  }
}

}  // namespace umf
