// Timings of the default_small model's building blocks (not a pass/fail test:
// every case is DISABLED_ and runs with --gtest_also_run_disabled_tests).
// Median of 20 calls after 3 warm-ups, 2 threads, under InferenceMode.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "umf/model/model_file.h"

using namespace umf;

namespace {
template <class F>
double median_ms(F f, int runs = 20) {
  for (int i = 0; i < 3; ++i) f();
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(ms.begin(), ms.begin() + runs / 2, ms.end());
  return ms[runs / 2];
}
}  // namespace

TEST(ModelBench, DISABLED_DefaultSmallStepTimes) {
  // UMF_BENCH_THREADS overrides the default of 2 threads.
  const char* threads = std::getenv("UMF_BENCH_THREADS");
  torch::set_num_threads(threads ? std::atoi(threads) : 2);
  std::printf("threads: %d\n", torch::get_num_threads());
  torch::manual_seed(0);
  auto c = UmfConfig::default_small();
  UmfModel m(c);
  m->eval();
  std::printf("parameters: text %lld, vae %lld, pflow %lld, sflow %lld (adapter %lld), total %lld\n",
              (long long)count_parameters(*m->text), (long long)count_parameters(*m->vae),
              (long long)count_parameters(*m->pflow), (long long)count_parameters(*m->sflow),
              (long long)count_parameters(*m->sflow->adapter), (long long)count_parameters(*m));
  c10::InferenceMode guard;
  auto ids = torch::randint(4, c.vocab_size, {1, 12}, torch::kLong);
  auto cond = m->text->forward(ids);
  auto pair = cat_conditions(cond, m->text->empty(1));
  auto ds = torch::zeros({1}, torch::kLong);
  auto t = torch::tensor({0.5f});
  for (int level = 0; level < c.pyramid_stages; ++level) {
    auto z = torch::randn({1, m->pflow->schedule.tokens(level), c.latent_dim});
    double ms = median_ms([&] { m->pflow->denoiser->guided(z, t, ds, pair, 3.0, level); });
    std::printf("P-Flow step, %d latent tokens, batch 2 (cond+uncond): %.2f ms\n",
                m->pflow->schedule.tokens(level), ms);
  }
  auto prev = torch::randn({1, 1, c.latent_tokens, c.latent_dim});
  auto z = torch::randn({1, c.latent_tokens, c.latent_dim});
  std::printf("S-Flow step, 16 tokens, batch 2 (cond+uncond): %.2f ms\n",
              median_ms([&] { m->sflow->denoiser->guided(z, t, ds, pair, 3.0, 0); }));
  std::printf("S-Flow context adapter, 1 previous agent: %.2f ms\n", median_ms([&] { m->sflow->context(prev); }));
  // The longest motion the model holds (10 s: 200 frames at the default's 20 fps).
  const int frames = c.max_frames;
  std::printf("VAE decode, %d frames, 1 person: %.2f ms\n", frames, median_ms([&] { m->vae->decode(z, frames); }, 10));
  auto z2 = torch::randn({2, c.latent_tokens, c.latent_dim});
  std::printf("VAE decode, %d frames, 2 people batched: %.2f ms\n", frames,
              median_ms([&] { m->vae->decode(z2, frames); }, 10));
  FlowSampleOptions o;
  o.steps = c.pflow_steps;
  o.guidance = c.guidance;
  std::printf("P-Flow sample, 45 + 5 Euler steps: %.1f ms\n",
              median_ms([&] { m->pflow->sample(pair, ds, o); }, 5));
  o.steps = {c.sflow_steps};
  std::printf("S-Flow sample, 10 Euler steps: %.1f ms\n", median_ms([&] { m->sflow->sample(prev, pair, ds, o); }, 5));
  auto a = torch::randn({1024, 1024}), b = torch::randn({1024, 1024});
  double mm = median_ms([&] { torch::mm(a, b); }, 10);
  std::printf("1024 matmul: %.2f ms = %.0f GFLOP/s\n", mm, 2.0 * 1024 * 1024 * 1024 / (mm * 1e6));
}
