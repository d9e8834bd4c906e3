// A torch module's weights to and from the project's tensor files
// (umf/core/tensor_file.h): every parameter and buffer under its full module
// name ("vae.decoder.layers.0.linear1.weight").
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "umf/core/tensor_file.h"

namespace umf {

// Contiguous CPU copies of the module's parameters and buffers, floating
// point ones cast to `float_dtype` (float32 or float16), ready to write.
struct ModuleTensors {
  std::vector<torch::Tensor> keep;  // owns the bytes the entries point at
  std::vector<TensorToWrite> entries;
};
ModuleTensors module_tensors(const torch::nn::Module& module, TensorDtype float_dtype);

// Copies the file's tensors into the module's, which must match exactly:
// the same names, the same shapes, no tensor missing or extra; a floating
// point tensor may be stored in any floating dtype. Throws DataError naming
// the file and the first tensor that does not fit.
void load_module_tensors(torch::nn::Module& module, const TensorFile& file);

}  // namespace umf
