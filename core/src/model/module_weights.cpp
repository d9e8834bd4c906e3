#include "umf/model/module_weights.h"

#include <set>

#include "umf/core/error.h"

namespace umf {

namespace {
torch::ScalarType scalar_type(TensorDtype d) {
  switch (d) {
    case TensorDtype::kFloat32: return torch::kFloat32;
    case TensorDtype::kFloat16: return torch::kFloat16;
    case TensorDtype::kBFloat16: return torch::kBFloat16;
    case TensorDtype::kInt64: return torch::kInt64;
  }
  return torch::kFloat32;
}

TensorDtype tensor_dtype(torch::ScalarType t) {
  if (t == torch::kFloat32) return TensorDtype::kFloat32;
  if (t == torch::kFloat16) return TensorDtype::kFloat16;
  if (t == torch::kBFloat16) return TensorDtype::kBFloat16;
  if (t == torch::kInt64) return TensorDtype::kInt64;
  throw InvalidArgument(std::string("tensor file: cannot store dtype ") + c10::toString(t));
}

bool is_float(TensorDtype d) { return d != TensorDtype::kInt64; }

std::vector<std::pair<std::string, torch::Tensor>> named_tensors(const torch::nn::Module& module) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : module.named_parameters()) out.emplace_back(p.key(), p.value());
  for (const auto& b : module.named_buffers()) out.emplace_back(b.key(), b.value());
  return out;
}

std::string shape_text(const std::vector<int64_t>& s) { return c10::str(c10::IntArrayRef(s)); }
}  // namespace

ModuleTensors module_tensors(const torch::nn::Module& module, TensorDtype float_dtype) {
  torch::NoGradGuard no_grad;
  ModuleTensors out;
  for (const auto& [name, tensor] : named_tensors(module)) {
    torch::Tensor t = tensor.detach().to(torch::kCPU);
    if (t.is_floating_point()) t = t.to(scalar_type(float_dtype));
    t = t.contiguous();
    out.keep.push_back(t);
    out.entries.push_back({name, tensor_dtype(t.scalar_type()), t.sizes().vec(), t.data_ptr(),
                           static_cast<size_t>(t.numel() * t.element_size())});
  }
  return out;
}

void load_module_tensors(torch::nn::Module& module, const TensorFile& file) {
  torch::NoGradGuard no_grad;
  std::set<std::string> used;
  for (auto& [name, tensor] : named_tensors(module)) {
    const TensorRecord& r = file.at(name);
    if (r.shape != tensor.sizes().vec())
      throw DataError(file.path(), "tensor '" + name + "' has shape " + shape_text(r.shape) + ", the configuration needs " +
                                       shape_text(tensor.sizes().vec()));
    if (is_float(r.dtype) != tensor.is_floating_point())
      throw DataError(file.path(), "tensor '" + name + "' is stored as " + dtype_name(r.dtype) + ", which does not fit");
    // from_blob only views the mapped bytes; copy_ converts and owns.
    auto view = torch::from_blob(const_cast<std::byte*>(r.data), r.shape, torch::TensorOptions(scalar_type(r.dtype)));
    tensor.copy_(view);
    used.insert(name);
  }
  for (const auto& [name, record] : file.tensors())
    if (!used.count(name)) throw DataError(file.path(), "tensor '" + name + "' belongs to no part of the model");
}

}  // namespace umf
