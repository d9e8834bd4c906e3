#include "umf/model/samplers.h"

#include "umf/core/error.h"

namespace umf {

Integrator integrator_from_name(const std::string& name) {
  if (name == "euler") return Integrator::kEuler;
  if (name == "rk4") return Integrator::kRk4;
  throw InvalidArgument("unknown integrator '" + name + "' (euler | rk4)");
}

namespace {
void require_steps(int steps) {
  if (steps < 1) throw InvalidArgument("an integrator needs at least one step");
}
}  // namespace

torch::Tensor euler_integrate(const VelocityField& v, torch::Tensor x, double t0, double t1, int steps) {
  require_steps(steps);
  const double h = (t1 - t0) / steps;
  for (int m = 0; m < steps; ++m) x = x + h * v(x, t0 + m * h);
  return x;
}

torch::Tensor rk4_integrate(const VelocityField& v, torch::Tensor x, double t0, double t1, int steps) {
  require_steps(steps);
  const double h = (t1 - t0) / steps;
  for (int m = 0; m < steps; ++m) {
    const double t = t0 + m * h;
    auto k1 = v(x, t);
    auto k2 = v(x + 0.5 * h * k1, t + 0.5 * h);
    auto k3 = v(x + 0.5 * h * k2, t + 0.5 * h);
    auto k4 = v(x + h * k3, t + h);
    x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return x;
}

torch::Tensor integrate(Integrator method, const VelocityField& v, torch::Tensor x, double t0, double t1, int steps) {
  return method == Integrator::kRk4 ? rk4_integrate(v, std::move(x), t0, t1, steps)
                                    : euler_integrate(v, std::move(x), t0, t1, steps);
}

}  // namespace umf
