// Linear layers with their weights packed once, for generation. The BLAS
// packs a weight matrix again on every product; at the 14-38 rows of one
// scene's flow step that packing costs more than the product itself, so the
// pyramid's low-resolution steps saved little time. oneDNN's matmul runs on
// weights reordered into its own blocked layout once, when a model is loaded
// for generation (docs/RESULTS.md, "Weights packed once").
//
// Usage: PackedWeights::pack(model) after loading; then, on the generating
// thread, a PackedWeightsScope around the forward passes. Layers call
// umf::linear(*layer, x), which uses the packed copy inside a scope and
// libtorch's linear everywhere else (training, bf16 autocast, gradients).
// Pre-norm transformer stacks are packed a second time, cut in two halves
// for two threads (tensor_parallel_stack.h), and run so inside a scope.
#pragma once

#include <memory>
#include <unordered_map>

#include <torch/torch.h>

namespace umf {

class PackedLinear;
class TensorParallelStack;
struct TransformerStackImpl;

// Packed copies of every Linear of a module tree whose weights no longer change.
class PackedWeights {
 public:
  // Empty (every layer falls back to libtorch) when oneDNN cannot run here.
  static std::shared_ptr<PackedWeights> pack(torch::nn::Module& model);
  ~PackedWeights();

  const PackedLinear* find(const torch::nn::LinearImpl* layer) const;
  // The two-thread split of a pre-norm stack (tensor_parallel_stack.h), or nullptr.
  const TensorParallelStack* find(const TransformerStackImpl* stack) const;
  size_t size() const { return layers_.size(); }

 private:
  std::unordered_map<const torch::nn::LinearImpl*, std::unique_ptr<PackedLinear>> layers_;
  std::unordered_map<const TransformerStackImpl*, std::unique_ptr<TensorParallelStack>> stacks_;
};

// While alive, linear() on this thread uses `weights` (nullptr: none).
class PackedWeightsScope {
 public:
  explicit PackedWeightsScope(const PackedWeights* weights);
  ~PackedWeightsScope();
  PackedWeightsScope(const PackedWeightsScope&) = delete;
  PackedWeightsScope& operator=(const PackedWeightsScope&) = delete;

 private:
  const PackedWeights* previous_;
};

// layer(x) for x [..., in]: through the packed weights when a scope provides
// them, x is fp32, autocast is off and no gradient is recorded.
torch::Tensor linear(torch::nn::LinearImpl& layer, const torch::Tensor& x);

// gelu(layer(x)) (erf GELU, libtorch's default), in one pass with the packed weights.
torch::Tensor linear_gelu(torch::nn::LinearImpl& layer, const torch::Tensor& x);

// stack(x) on its two-thread split (tensor_parallel_stack.h) inside a scope
// with weights, when no gradient is recorded and no dropout is active;
// undefined where the stack must run block by block.
torch::Tensor tensor_parallel_forward(TransformerStackImpl& stack, const torch::Tensor& x,
                                      const torch::Tensor& key_valid);

// True inside a scope with weights while no gradient is recorded and autocast
// is off: where generation's own kernels may replace libtorch's operators.
bool generation_kernels_active();

}  // namespace umf
