// Transformer building blocks shared by the text encoder, the motion VAE, the
// flow denoisers and the S-Flow context adapter: multi-head self-attention with
// a key padding mask, a block (pre- or post-norm), a plain stack and the
// MLD-style skip transformer.
//
// Checkpoint names: attn.qkv, attn.out, norm1, norm2, ff1, ff2;
// stacks: blocks.N, norm; skip transformer: in_blocks.N, middle, out_blocks.N,
// fuse.N, norm. (Names are Python identifiers: archives store them as TorchScript.)
#pragma once

#include <torch/torch.h>

namespace umf {

struct TransformerOptions {
  int width = 256;
  int heads = 4;
  int ff = 512;
  double dropout = 0.0;
  bool norm_first = true;
};

struct SelfAttentionImpl : torch::nn::Module {
  SelfAttentionImpl(int width, int heads, double dropout);
  // x: [B, L, d]; key_valid: [B, L] bool (true = attend), or undefined for all.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& key_valid);

  int heads;
  double dropout;
  torch::nn::Linear qkv{nullptr}, out{nullptr};
};
TORCH_MODULE(SelfAttention);

struct TransformerBlockImpl : torch::nn::Module {
  explicit TransformerBlockImpl(const TransformerOptions& options);
  // x: [B, L, d]; key_valid: [B, L] bool or undefined.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& key_valid);

  TransformerOptions options;
  SelfAttention attn{nullptr};
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Linear ff1{nullptr}, ff2{nullptr};
  torch::nn::Dropout drop{nullptr};
};
TORCH_MODULE(TransformerBlock);

// N blocks, then a final layer norm (pre-norm stacks need it; post-norm ones
// keep it as MLD does).
struct TransformerStackImpl : torch::nn::Module {
  TransformerStackImpl(const TransformerOptions& options, int layers);
  // x: [B, L, d]; key_valid: [B, L] bool or undefined.
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& key_valid);

  torch::nn::ModuleList blocks;
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(TransformerStack);

// (L-1)/2 in-blocks, one middle block, (L-1)/2 out-blocks; each out-block first
// fuses its skip with Linear(2d -> d). Final layer norm. L must be odd.
struct SkipTransformerImpl : torch::nn::Module {
  SkipTransformerImpl(const TransformerOptions& options, int layers);
  // x: [B, L, d]; key_valid: [B, L] bool or undefined.
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& key_valid);

  torch::nn::ModuleList in_blocks, out_blocks, fuse;
  TransformerBlock middle{nullptr};
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(SkipTransformer);

// Number of scalar parameters of a module (recursively).
int64_t count_parameters(torch::nn::Module& module);

}  // namespace umf
