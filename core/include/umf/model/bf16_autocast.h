// bf16 autocast on the CPU for one scope: matrix products in bfloat16
// (oneDNN's avx512_bf16 kernels), everything else as the model code asks
// (the residual stream, layer norms, softmax and outputs stay fp32).
#pragma once

#include <ATen/autocast_mode.h>

namespace umf {

class Bf16Autocast {
 public:
  explicit Bf16Autocast(bool on) : on_(on) {
    if (!on_) return;
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::set_cpu_enabled(true);
  }
  // The cache of bf16 weight copies goes too: a training step changes the
  // weights, and a later scope must not read stale copies.
  ~Bf16Autocast() {
    if (!on_) return;
    at::autocast::set_cpu_enabled(false);
    at::autocast::clear_cache();
  }
  Bf16Autocast(const Bf16Autocast&) = delete;
  Bf16Autocast& operator=(const Bf16Autocast&) = delete;

 private:
  bool on_;
};

}  // namespace umf
