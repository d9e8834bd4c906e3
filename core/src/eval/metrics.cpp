// The evaluation metrics. FID needs a matrix square root: the trace of
// sqrt(S1 S2) is the sum of square roots of the eigenvalues of the symmetric
// sqrt(S1) S2 sqrt(S1), which torch's symmetric eigensolver gives directly.
#include "umf/eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <torch/torch.h>

#include "umf/core/error.h"

namespace umf {
namespace {

torch::Tensor as_tensor(const Embeddings& e) {
  return torch::from_blob(const_cast<float*>(e.data.data()), {e.rows, e.dim}, torch::kFloat32).to(torch::kFloat64);
}

double distance(const Embeddings& a, int i, const Embeddings& b, int j) {
  double s = 0.0;
  for (int d = 0; d < a.dim; ++d) {
    double x = static_cast<double>(a.row(i)[d]) - b.row(j)[d];
    s += x * x;
  }
  return std::sqrt(s);
}

}  // namespace

Interval interval95(const std::vector<double>& values) {
  Interval out;
  if (values.empty()) return out;
  double sum = 0.0;
  for (double v : values) sum += v;
  out.mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) return out;
  double sq = 0.0;
  for (double v : values) sq += (v - out.mean) * (v - out.mean);
  const double sd = std::sqrt(sq / static_cast<double>(values.size() - 1));
  out.half_width = 1.96 * sd / std::sqrt(static_cast<double>(values.size()));
  return out;
}

double frechet_distance(const Embeddings& a, const Embeddings& b) {
  if (a.rows < 2 || b.rows < 2) throw InvalidArgument("FID needs at least two embeddings in each set");
  if (a.dim != b.dim) throw InvalidArgument("FID of embeddings of different widths");
  torch::NoGradGuard no_grad;
  auto x = as_tensor(a), y = as_tensor(b);
  auto mu1 = x.mean(0), mu2 = y.mean(0);
  auto c1 = (x - mu1).t().matmul(x - mu1) / (a.rows - 1);
  auto c2 = (y - mu2).t().matmul(y - mu2) / (b.rows - 1);
  auto [e1, v1] = torch::linalg_eigh(c1);
  auto sqrt_c1 = v1.matmul(torch::diag(e1.clamp_min(0.0).sqrt())).matmul(v1.t());
  auto m = sqrt_c1.matmul(c2).matmul(sqrt_c1);
  auto [em, vm] = torch::linalg_eigh(0.5 * (m + m.t()));
  const double trace_sqrt = em.clamp_min(0.0).sqrt().sum().item<double>();
  const double mean_term = (mu1 - mu2).pow(2).sum().item<double>();
  return std::max(0.0, mean_term + c1.trace().item<double>() + c2.trace().item<double>() - 2.0 * trace_sqrt);
}

RetrievalScores r_precision(const Embeddings& motions, const Embeddings& texts, int batch, uint64_t seed) {
  if (motions.rows != texts.rows || motions.dim != texts.dim)
    throw InvalidArgument("R-precision: motions and captions must be row-aligned and of one width");
  if (batch < 3 || motions.rows < batch)
    throw InvalidArgument("R-precision: " + std::to_string(motions.rows) + " motions do not fill a batch of " +
                          std::to_string(batch));
  std::vector<int> order(static_cast<size_t>(motions.rows));
  for (int i = 0; i < motions.rows; ++i) order[static_cast<size_t>(i)] = i;
  std::mt19937_64 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  const int batches = motions.rows / batch;
  RetrievalScores s;
  long counted = 0;
  std::vector<double> d(static_cast<size_t>(batch));
  for (int b = 0; b < batches; ++b) {
    for (int i = 0; i < batch; ++i) {
      const int m = order[static_cast<size_t>(b * batch + i)];
      for (int j = 0; j < batch; ++j) d[static_cast<size_t>(j)] = distance(motions, m, texts, order[static_cast<size_t>(b * batch + j)]);
      const double own = d[static_cast<size_t>(i)];
      int closer = 0;  // captions strictly nearer than the motion's own
      for (int j = 0; j < batch; ++j) closer += j != i && d[static_cast<size_t>(j)] < own;
      s.top1 += closer < 1;
      s.top2 += closer < 2;
      s.top3 += closer < 3;
      s.mm_dist += own;
      ++counted;
    }
  }
  s.top1 /= counted;
  s.top2 /= counted;
  s.top3 /= counted;
  s.mm_dist /= counted;
  return s;
}

double diversity(const Embeddings& e, int pairs, uint64_t seed) {
  if (e.rows < 2) throw InvalidArgument("diversity needs at least two embeddings");
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick(0, e.rows - 1);
  double sum = 0.0;
  for (int p = 0; p < pairs; ++p) {
    int i = pick(rng), j = pick(rng);
    while (j == i) j = pick(rng);
    sum += distance(e, i, e, j);
  }
  return pairs > 0 ? sum / pairs : 0.0;
}

double multimodality(const std::vector<Embeddings>& groups, int pairs, uint64_t seed) {
  double sum = 0.0;
  int counted = 0;
  for (size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].rows < 2) continue;
    sum += diversity(groups[g], pairs, seed + g);
    ++counted;
  }
  if (counted == 0) throw InvalidArgument("MultiModality needs prompts with at least two samples");
  return sum / counted;
}

double nearest_distance(const Embeddings& queries, const Embeddings& reference, const std::vector<int>& query_group,
                        const std::vector<int>& reference_group) {
  if (queries.rows < 1 || reference.rows < 1) throw InvalidArgument("nearest distance of an empty set");
  const bool grouped = !query_group.empty() && !reference_group.empty();
  double sum = 0.0;
  for (int q = 0; q < queries.rows; ++q) {
    double best = std::numeric_limits<double>::infinity();
    for (int r = 0; r < reference.rows; ++r) {
      if (grouped && query_group[static_cast<size_t>(q)] == reference_group[static_cast<size_t>(r)]) continue;
      best = std::min(best, distance(queries, q, reference, r));
    }
    if (!std::isfinite(best)) throw InvalidArgument("nearest distance: a query has no reference outside its group");
    sum += best;
  }
  return sum / queries.rows;
}

Embeddings select_rows(const Embeddings& e, const std::vector<int>& rows) {
  Embeddings out;
  out.dim = e.dim;
  out.rows = static_cast<int>(rows.size());
  for (int r : rows) out.data.insert(out.data.end(), e.row(r), e.row(r) + e.dim);
  return out;
}

}  // namespace umf
