// Derives independent seeds from (seed, index) pairs: splitmix64 of a combined
// key. Training, the evaluator's training and the evaluation all draw their
// per-step and per-replication streams through it. The salt separates their
// streams; changing a salt or the formula changes every committed model's
// training record, so neither may change.
#pragma once

#include <cstdint>

namespace umf {

inline uint64_t mix_seed(uint64_t a, uint64_t b, uint64_t salt = 0x632BE59BD9B4E019ull) {
  uint64_t z = a * 0x9E3779B97F4A7C15ull + b + salt;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace umf
