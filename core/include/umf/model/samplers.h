// ODE integrators for the flows: x' = v(x, t) from t0 to t1 in equal steps.
#pragma once

#include <functional>
#include <string>

#include <torch/torch.h>

namespace umf {

using VelocityField = std::function<torch::Tensor(const torch::Tensor& x, double t)>;

enum class Integrator { kEuler, kRk4 };
Integrator integrator_from_name(const std::string& name);  // "euler" | "rk4"

// x_{m+1} = x_m + h v(x_m, t_m); one field evaluation per step.
torch::Tensor euler_integrate(const VelocityField& v, torch::Tensor x, double t0, double t1, int steps);
// Classical 4th-order Runge-Kutta; four field evaluations per step.
torch::Tensor rk4_integrate(const VelocityField& v, torch::Tensor x, double t0, double t1, int steps);
torch::Tensor integrate(Integrator method, const VelocityField& v, torch::Tensor x, double t0, double t1, int steps);

}  // namespace umf
