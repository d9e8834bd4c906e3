// Plain C++ kernels for the short sequences of one scene's flow steps (7 to
// 19 tokens, twice for guidance), used by the transformer blocks inside a
// PackedWeightsScope. There libtorch's attention is some nine operators
// (permute, two matmuls, scale, softmax, transpose, copies) and its layer
// norm runs on the thread pool: at 14 rows each operator's fixed cost is
// most of its time (docs/RESULTS.md, "Short-sequence kernels").
#pragma once

#include <cstdint>

namespace umf {

// Scaled dot-product attention read straight from a qkv projection's rows.
// qkv: [B * L, 3 * H * dh] row-major, each row q, k, v of H heads of dh;
// key_valid: [B * L] (true = attend) or nullptr for all; y: [B * L, H * dh].
// dh must be a multiple of 8 (std::invalid_argument otherwise).
// A query whose keys are all masked gets NaN, as libtorch's softmax gives.
// On a CPU with AVX-512 the products run in sixteen lanes where dh allows
// it, with the same bits as in eight; wide_lanes false keeps eight (for
// checking that).
void attend_short_sequences(const float* qkv, const bool* key_valid, int64_t B, int64_t L, int64_t H, int64_t dh,
                            float* y, bool wide_lanes = true);

// Whether this CPU runs attend_short_sequences in sixteen lanes (AVX-512).
bool attention_has_wide_lanes();

// Layer norm of `rows` rows of `width`: y = (x - mean) / sqrt(var + eps) * gamma + beta.
void layer_norm_rows(const float* x, const float* gamma, const float* beta, int64_t rows, int64_t width, double eps,
                     float* y);

}  // namespace umf
