#include "umf/model/transformer.h"

#include <cmath>

#include "umf/model/packed_linear.h"
#include "umf/model/short_sequence_kernels.h"

namespace umf {
namespace {

// layer(x) over the last dimension; generation's own kernel inside a packed scope.
torch::Tensor layer_norm(torch::nn::LayerNormImpl& layer, const torch::Tensor& x) {
  const auto& shape = layer.options.normalized_shape();
  if (!generation_kernels_active() || x.scalar_type() != torch::kFloat || !x.device().is_cpu() || x.numel() == 0 ||
      shape.size() != 1 || x.size(-1) != shape[0] || !layer.options.elementwise_affine())
    return layer.forward(x);
  const auto in = x.contiguous();
  auto y = torch::empty_like(in);
  layer_norm_rows(in.data_ptr<float>(), layer.weight.data_ptr<float>(), layer.bias.data_ptr<float>(),
                  in.numel() / shape[0], shape[0], layer.options.eps(), y.data_ptr<float>());
  return y;
}

}  // namespace

SelfAttentionImpl::SelfAttentionImpl(int width, int heads_, double dropout_) : heads(heads_), dropout(dropout_) {
  qkv = register_module("qkv", torch::nn::Linear(width, 3 * width));
  out = register_module("out", torch::nn::Linear(width, width));
}

torch::Tensor SelfAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& key_valid) {
  // x: [B, L, d] -> qkv: [3, B, H, L, d/H]
  const int64_t B = x.size(0), L = x.size(1), d = x.size(2), dh = d / heads;
  if (generation_kernels_active() && x.scalar_type() == torch::kFloat && x.device().is_cpu() && B * L > 0 && dh % 8 == 0 &&
      !(dropout > 0.0 && is_training())) {
    const auto rows = linear(*qkv, x).contiguous();  // [B, L, 3d]
    const auto valid = key_valid.defined() ? key_valid.to(torch::kBool).contiguous() : key_valid;
    auto y = torch::empty({B, L, d}, rows.options());
    attend_short_sequences(rows.data_ptr<float>(), valid.defined() ? valid.data_ptr<bool>() : nullptr, B, L, heads,
                           dh, y.data_ptr<float>());
    return linear(*out, y);
  }
  auto q_k_v = linear(*qkv, x).view({B, L, 3, heads, dh}).permute({2, 0, 3, 1, 4});
  auto q = q_k_v[0], k = q_k_v[1], v = q_k_v[2];
  // scores: [B, H, L, L]
  auto scores = torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(static_cast<double>(dh)));
  if (key_valid.defined())
    scores = scores.masked_fill(key_valid.logical_not().view({B, 1, 1, L}), -std::numeric_limits<float>::infinity());
  // In fp32 under bf16 autocast (training with --precision bf16) as well.
  auto weights = torch::softmax(scores, -1, torch::kFloat);
  if (dropout > 0.0 && is_training()) weights = torch::dropout(weights, dropout, true);
  // [B, H, L, dh] -> [B, L, d]
  auto y = torch::matmul(weights, v).transpose(1, 2).reshape({B, L, d});
  return linear(*out, y);
}

TransformerBlockImpl::TransformerBlockImpl(const TransformerOptions& o) : options(o) {
  attn = register_module("attn", SelfAttention(o.width, o.heads, o.dropout));
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({o.width})));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({o.width})));
  ff1 = register_module("ff1", torch::nn::Linear(o.width, o.ff));
  ff2 = register_module("ff2", torch::nn::Linear(o.ff, o.width));
  drop = register_module("drop", torch::nn::Dropout(o.dropout));
}

torch::Tensor TransformerBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& key_valid) {
  // x: [B, L, d] -> [B, L, d]
  // The residual stream and the layer norms stay fp32 when bf16 autocast
  // hands a block a projection's bf16 output.
  if (x.scalar_type() != torch::kFloat) return forward(x.to(torch::kFloat), key_valid);
  auto feed = [&](const torch::Tensor& h) { return drop->forward(linear(*ff2, linear_gelu(*ff1, h))); };
  if (options.norm_first) {
    auto h = x + drop->forward(attn->forward(layer_norm(*norm1, x), key_valid));
    return h + feed(layer_norm(*norm2, h));
  }
  auto h = layer_norm(*norm1, x + drop->forward(attn->forward(x, key_valid)));
  return layer_norm(*norm2, h + feed(h));
}

TransformerStackImpl::TransformerStackImpl(const TransformerOptions& o, int layers) {
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int i = 0; i < layers; ++i) blocks->push_back(TransformerBlock(o));
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({o.width})));
}

torch::Tensor TransformerStackImpl::forward(torch::Tensor x, const torch::Tensor& key_valid) {
  // x: [B, L, d] -> [B, L, d]
  // Generating, a pre-norm stack runs split between two threads (tensor_parallel_stack.h).
  if (auto y = tensor_parallel_forward(*this, x, key_valid); y.defined()) return y;
  for (auto& block : *blocks) x = block->as<TransformerBlock>()->forward(x, key_valid);
  return layer_norm(*norm, x);
}

SkipTransformerImpl::SkipTransformerImpl(const TransformerOptions& o, int layers) {
  TORCH_CHECK(layers >= 1 && layers % 2 == 1, "a skip transformer needs an odd number of layers");
  const int half = (layers - 1) / 2;
  in_blocks = register_module("in_blocks", torch::nn::ModuleList());
  out_blocks = register_module("out_blocks", torch::nn::ModuleList());
  fuse = register_module("fuse", torch::nn::ModuleList());
  for (int i = 0; i < half; ++i) {
    in_blocks->push_back(TransformerBlock(o));
    out_blocks->push_back(TransformerBlock(o));
    fuse->push_back(torch::nn::Linear(2 * o.width, o.width));
  }
  middle = register_module("middle", TransformerBlock(o));
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({o.width})));
}

torch::Tensor SkipTransformerImpl::forward(torch::Tensor x, const torch::Tensor& key_valid) {
  // x: [B, L, d] -> [B, L, d]
  std::vector<torch::Tensor> skips;
  for (auto& block : *in_blocks) {
    x = block->as<TransformerBlock>()->forward(x, key_valid);
    skips.push_back(x);
  }
  x = middle->forward(x, key_valid);
  for (size_t i = 0; i < out_blocks->size(); ++i) {
    x = linear(*fuse[i]->as<torch::nn::Linear>(), torch::cat({x, skips.back()}, -1));
    skips.pop_back();
    x = out_blocks[i]->as<TransformerBlock>()->forward(x, key_valid);
  }
  return layer_norm(*norm, x);
}

int64_t count_parameters(torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

}  // namespace umf
