// The packed product behind umf::linear (packed_linear.h), for the model's
// own translation units: the tensor-parallel stack runs it on raw rows.
#pragma once

#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_map>

#include <oneapi/dnnl/dnnl.hpp>
#include <torch/torch.h>

namespace umf {

// The CPU engine every packed product runs on (throws dnnl::error where oneDNN cannot run).
const dnnl::engine& cpu_engine();

// y = x W^T + b with W [out, in] reordered for oneDNN's matmul, and
// optionally GELU(y) in the same pass. A primitive is made for each row count
// (and GELU or not) the first time it is seen; each names the weight layout it
// wants, and each layout is packed once.
class PackedLinear {
 public:
  // bias may be undefined. The weights' storage is shared: it must not change.
  PackedLinear(const torch::Tensor& weight, const torch::Tensor& bias);

  // Undefined when oneDNN cannot run this shape here, or only with its slow
  // reference code: the caller then uses libtorch's linear.
  torch::Tensor forward(const torch::Tensor& x, bool then_gelu) const;

  // y [rows, out] = x [rows, in] W^T + b (then GELU), row-major, on the
  // calling thread's OpenMP team (one thread inside a parallel region).
  // Call prepare first: false there means this shape must not come here.
  void multiply(const float* x, int64_t rows, float* y, bool then_gelu) const;
  // Makes the primitive for `rows` now; false when it would not be fast.
  bool prepare(int64_t rows, bool then_gelu) const { return plan_for(rows, then_gelu).fast; }

  int64_t in_features() const { return in_; }
  int64_t out_features() const { return out_; }

 private:
  // One thread's memory objects for a plan; `map` holds the same objects.
  struct Arguments {
    dnnl::memory src, dst;
    std::unordered_map<int, dnnl::memory> map;
  };

  struct Plan {
    dnnl::memory::desc src, bias, dst, scratchpad;
    dnnl::matmul matmul;
    const dnnl::memory* weights = nullptr;
    bool fast = false;
    // Guarded by PackedLinear::mutex_.
    mutable std::map<std::thread::id, std::shared_ptr<Arguments>> arguments;
  };

  static constexpr int64_t kOneThreadMultiplyAdds = int64_t{1} << 20;

  // Threads that come and go (the add-on generates on a new one each time)
  // would grow the map without end: past this many it starts again.
  static constexpr size_t kThreadsKept = 16;

  std::shared_ptr<Arguments> arguments_for(const Plan& plan) const;
  // The product of a fast plan (forward and multiply look the plan up once).
  void run(const Plan& plan, const float* x, int64_t rows, float* y) const;
  const Plan& plan_for(int64_t rows, bool then_gelu) const;

  torch::Tensor weight_, bias_;
  int64_t in_, out_;
  mutable std::mutex mutex_;
  mutable std::map<std::pair<int64_t, bool>, Plan> plans_;
  mutable std::list<dnnl::memory> packed_;  // a list keeps each element's address
};

}  // namespace umf
