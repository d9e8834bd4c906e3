// A pre-norm TransformerStack run by two threads that split every block
// between them, for generation. Each half owns half the attention heads and
// half the feed-forward units: its share of the qkv projection, its heads'
// attention and its rows of the output projection need nothing from the
// other half, and likewise its feed-forward units. The halves meet twice a
// block, to add their two partial sums into the residual stream, which both
// keep. Run operator by operator instead, every product of a flow step's
// 14-38 rows hands its work to the thread pool and waits for it, four to six
// times a block, and at these sizes the waiting costs about as much as the
// arithmetic (docs/RESULTS.md, "Two threads, one block").
//
// The halves are fixed at two, whatever the thread count: one thread runs
// both in turn, and gives the same bytes as two.
#pragma once

#include <memory>
#include <mutex>
#include <set>
#include <vector>

#include <torch/torch.h>

#include "umf/model/transformer.h"

namespace umf {

class PackedLinear;

class TensorParallelStack {
 public:
  // The stack's weights cut in two (a copy; the stack must not change after).
  // nullptr for a stack this cannot run: post-norm blocks, an odd number of
  // heads or feed-forward units, heads not a multiple of 8 wide.
  static std::unique_ptr<TensorParallelStack> split(TransformerStackImpl& stack);
  ~TensorParallelStack();

  // stack(x) for x [B, L, d] fp32 on the CPU; key_valid [B, L] bool (true =
  // attend) or undefined. Undefined when this cannot run it here (oneDNN
  // cannot, or more than two threads would do better on many rows): the
  // caller runs the stack as usual.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& key_valid) const;

 private:
  struct Block;
  TensorParallelStack() = default;

  int64_t width_ = 0, heads_ = 0, ff_ = 0;
  std::vector<Block> blocks_;
  torch::Tensor final_gamma_, final_beta_;
  double final_eps_ = 1e-5;
  mutable std::mutex prepared_mutex_;
  mutable std::set<int64_t> prepared_rows_;  // row counts whose primitives are all made and fast
};

}  // namespace umf
