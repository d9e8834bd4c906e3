// The evaluation protocol (InterGen's, DESIGN section 9) for a UMF model on a
// corpus split: text-motion metrics for single people and pairs (a Ground
// Truth row and the model's row, 95% intervals over replications, except
// MultiModality: measured once, its interval runs over prompts), physical
// metrics of generated against real motion, how near the two people of a
// pair come (pair_spacing.h), and per-agent metrics on the
// group scenes (N = 3..10, never trained on) that show whether error
// accumulates with the agent index. Also the evaluator's own sanity check.
//
// Torch-free header.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "umf/eval/metrics.h"
#include "umf/generator.h"

namespace umf {

// A titled table of intervals; a NaN mean prints as "-".
struct MetricTable {
  std::string name;                  // machine name, e.g. "text_single"
  std::string title;
  std::vector<std::string> columns;
  struct Row {
    std::string label;
    std::vector<Interval> values;
  };
  std::vector<Row> rows;
};

struct EvalReport {
  std::vector<MetricTable> tables;
  std::vector<std::pair<std::string, std::string>> facts;  // model, evaluator, clips, time, ...
  std::string to_table() const;   // aligned text, "mean ± half-width"
  std::string to_json() const;
  std::string to_csv() const;     // table,row,column,mean,half_width
};

struct EvalOptions {
  std::string model;              // model file
  std::string evaluator;          // evaluator file
  std::string data;               // corpus folder: humanml3d/, interhuman/ and groups/
  std::string split = "test";
  std::string label;              // the model's row label (default: the file name)
  // Which parts run: "single" (one person), "pair" (two people), "groups".
  std::vector<std::string> sets = {"single", "pair", "groups"};
  int replications = 20;
  int max_singles = -1;           // test clips generated per replication (-1: all)
  int max_pairs = -1;
  int max_groups = -1;            // group scenes (-1: all; 0: no group table)
  int group_replications = 1;
  int batch_singles = 32;         // R-precision batch sizes
  int batch_pairs = 96;
  int diversity_pairs = 300;
  int mm_prompts = 100;           // MultiModality: prompts x samples, pairs per prompt (0 prompts: skipped)
  int mm_samples = 30;
  int mm_pairs = 10;
  int pflow_low_steps = 45, pflow_high_steps = 5, sflow_steps = 10;
  float guidance = 3.0f;           // P-Flow's
  float sflow_guidance = 3.0f;
  float sflow_guided_until = 0.7f;  // GenerateParams::sflow_guided_until
  bool keep_apart = true;         // the generator's separation of overlapping people
  bool solve_skeleton = true;     // the generator's bone-length-true solve with planted feet
  bool bf16 = false;              // the generator's bf16 matrix products (GenerateParams::bf16)
  int generation_batch = 32;      // scenes per pass of the networks
  uint64_t seed = 1;
  int threads = 0;                // torch threads; 0 keeps the current setting
  // (stage, done, total)
  std::function<void(const std::string&, int, int)> progress;
};

// Throws InvalidArgument / DataError for bad options, files or data.
EvalReport evaluate_model(const EvalOptions& options);

// On real motion of `split`: R-precision and MM Dist of ground truth,
// the same with captions shuffled among the clips (chance), and the FID
// between two random halves of the clips.
EvalReport check_evaluator(const MotionEvaluator& evaluator, const std::vector<std::string>& data,
                           const std::string& split, int max_clips, int replications, uint64_t seed,
                           int batch_singles = 32, int batch_pairs = 96);

}  // namespace umf
