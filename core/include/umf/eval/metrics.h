// The InterGen evaluation metrics on evaluator embeddings, and 95% intervals
// over replications. Distances are Euclidean between unit-length embeddings,
// so they lie in [0, 2] (the papers' figures come from unnormalised
// embeddings of other evaluators and are not comparable in scale).
//
// Torch-free header.
#pragma once

#include <cstdint>
#include <vector>

#include "umf/eval/evaluator.h"

namespace umf {

// Mean and 95% half-width (1.96 standard errors) of per-replication values.
struct Interval {
  double mean = 0.0;
  double half_width = 0.0;
};
Interval interval95(const std::vector<double>& values);

// Frechet distance between Gaussians fitted to two embedding sets. Throws
// InvalidArgument for sets of fewer than two rows or of different widths.
double frechet_distance(const Embeddings& a, const Embeddings& b);

struct RetrievalScores {
  double top1 = 0, top2 = 0, top3 = 0;  // R-precision
  double mm_dist = 0;                   // mean distance of each motion to its own caption
};
// Rows of `motions` and `texts` belong together. They are shuffled into
// batches of `batch` (the remainder is dropped); within a batch each motion
// ranks all captions by distance. A caption at exactly the same distance as
// the motion's own (an identical caption of another clip) does not push it
// down. Throws InvalidArgument if fewer rows than one batch.
RetrievalScores r_precision(const Embeddings& motions, const Embeddings& texts, int batch, uint64_t seed);

// Mean distance between `pairs` random pairs of distinct rows (drawn with
// replacement).
double diversity(const Embeddings& embeddings, int pairs, uint64_t seed);

// Per prompt, the mean distance between `pairs` random pairs of its samples;
// averaged over prompts. Each group holds the samples of one prompt.
double multimodality(const std::vector<Embeddings>& groups, int pairs, uint64_t seed);

// Mean distance from each row of `queries` to its nearest row of `reference`,
// skipping reference rows whose `reference_group` equals the query's group
// (pass empty vectors to skip nothing). Throws InvalidArgument when a query
// has no reference row left.
double nearest_distance(const Embeddings& queries, const Embeddings& reference,
                        const std::vector<int>& query_group = {}, const std::vector<int>& reference_group = {});

// Rows `rows` of `e`, in that order.
Embeddings select_rows(const Embeddings& e, const std::vector<int>& rows);

}  // namespace umf
