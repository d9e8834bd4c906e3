// Writing the corpus: clips are generated in fixed chunks on worker threads;
// every chunk's results depend only on its clips' seeds and are merged in
// chunk order, so the files do not depend on the number of threads.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "choreography_detail.h"
#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/npy.h"

namespace fs = std::filesystem;

namespace umf {
namespace {

constexpr int kSingles = 0, kPairs = 1, kGroups = 2;
constexpr int kChunk = 32;

std::string single_id(long i) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06ld", i);
  return buf;
}

// 0 train, 1 val, 2 test: 80/10/10 from the clip's own seed.
int split_of(uint64_t seed, int kind, long index) {
  uint64_t h = clip_seed(seed, kind + 10, static_cast<uint64_t>(index)) % 10;
  return h < 8 ? 0 : h == 8 ? 1 : 2;
}

// Both people expressed in person 1's canonical frame at frame 0: floor at
// y = 0, person 1's pelvis above the origin, person 1 facing +Z.
std::vector<FloatArray> interhuman_people(std::vector<RotationMotion> people) {
  JointMotion first = forward_kinematics(people[0]);
  float floor = first.frames[0][0].y;
  for (const auto& f : first.frames)
    for (const auto& p : f) floor = std::min(floor, p.y);
  glm::vec3 origin(first.frames[0][kPelvis].x, floor, first.frames[0][kPelvis].z);
  glm::quat r = facing_to_z(first.frames[0]);
  std::vector<FloatArray> out;
  for (auto& m : people) {
    for (auto& root : m.root_positions) root = r * (root - origin);
    for (auto& rot : m.rotations) rot[kPelvis] = glm::normalize(r * rot[kPelvis]);
    out.push_back(features_from_rotations(m));
  }
  return out;
}

struct ChunkResult {
  std::vector<double> sum, sq;  // 263-d over training frames
  double rows = 0;
  long frames = 0;
  std::map<std::string, int> names;
  std::vector<std::pair<long, int>> splits;  // (index, split)
};

std::vector<Caption> to_captions(const std::vector<std::string>& texts) {
  std::vector<Caption> out;
  for (const auto& t : texts) out.push_back({t, tag_caption(t), 0.0f, 0.0f});
  return out;
}

}  // namespace

std::string CorpusStats::to_json() const {
  nlohmann::ordered_json j;
  j["singles"] = singles;
  j["pairs"] = pairs;
  j["groups"] = groups;
  j["train_groups"] = train_groups;
  j["single_frames_20fps"] = single_frames;
  j["pair_frames_30fps"] = pair_frames;
  j["group_frames_30fps"] = group_frames;
  j["actions"] = actions;
  j["interactions"] = interactions;
  j["group_activities"] = group_activities;
  j["splits"] = split_sizes;
  j["captions_version"] = captions_version;
  return j.dump(2) + "\n";
}

CorpusStats synthesize_corpus(const CorpusOptions& options) {
  if (options.out_dir.empty()) throw InvalidArgument("synthesize_corpus: no output folder");
  if (options.singles < 0 || options.pairs < 0 || options.groups < 0 || options.train_groups < 0)
    throw InvalidArgument("synthesize_corpus: clip counts must not be negative");
  if (options.threads < 1) throw InvalidArgument("synthesize_corpus: threads must be at least 1");
  const auto start = std::chrono::steady_clock::now();
  const fs::path out(options.out_dir);
  const std::string hml = (out / "humanml3d").string(), ih = (out / "interhuman").string(),
                    groups = (out / "groups").string();
  for (const auto& d : {hml, ih, groups}) fs::create_directories(d);

  const int counts[3] = {options.singles, options.pairs, options.groups + options.train_groups};
  std::vector<std::pair<int, long>> chunks;  // (kind, first index)
  for (int kind = 0; kind < 3; ++kind)
    for (long i = 0; i < counts[kind]; i += kChunk) chunks.push_back({kind, i});
  std::vector<ChunkResult> results(chunks.size());
  const long total = static_cast<long>(counts[0]) + counts[1] + counts[2];

  std::atomic<size_t> next{0};
  std::atomic<long> done{0};
  std::mutex mutex;
  std::exception_ptr failure;
  auto work = [&]() {
    try {
      for (size_t c = next++; c < chunks.size(); c = next++) {
        {
          std::lock_guard<std::mutex> lock(mutex);
          if (failure) return;
        }
        const int kind = chunks[c].first;
        const long first = chunks[c].second, last = std::min<long>(first + kChunk, counts[kind]);
        ChunkResult& r = results[c];
        if (kind == kSingles) {
          r.sum.assign(kHumanML3DFeatureDim, 0.0);
          r.sq.assign(kHumanML3DFeatureDim, 0.0);
        }
        for (long i = first; i < last; ++i) {
          const uint64_t seed = clip_seed(options.seed, kind, static_cast<uint64_t>(i));
          // Group scenes: the first `groups` are the test split, the rest train.
          const int split = kind == kGroups ? (i < options.groups ? 2 : 0) : split_of(options.seed, kind, i);
          r.splits.push_back({i, split});
          if (kind == kSingles) {
            SingleClip clip = generate_single_clip(seed, 20.0f);
            std::set<std::string> seen;
            for (const auto& s : clip.segments)
              if (seen.insert(s.action).second) ++r.names[s.action];
            JointMotion joints = canonicalize(forward_kinematics(clip.motion));
            const std::string id = single_id(i);
            write_humanml3d_clip(hml, id, joints, to_captions(clip.captions));
            r.frames += joints.num_frames();
            if (split == 0) {
              FloatArray f = read_npy((fs::path(hml) / "new_joint_vecs" / (id + ".npy")).string());
              for (int64_t t = 0; t < f.rows(); ++t) {
                const float* row = f.row(t);
                for (int k = 0; k < kHumanML3DFeatureDim; ++k) {
                  r.sum[k] += row[k];
                  r.sq[k] += static_cast<double>(row[k]) * row[k];
                }
              }
              r.rows += static_cast<double>(f.rows());
            }
          } else if (kind == kPairs) {
            PairScene scene = generate_pair_scene(seed, 30.0f);
            ++r.names[scene.interaction];
            auto people = interhuman_people(scene.people);
            r.frames += people[0].rows();
            write_interhuman_scene(ih, std::to_string(i + 1), people, scene.captions);
          } else {
            GroupScene scene = generate_group_scene(seed, 30.0f);
            ++r.names[scene.activity];
            auto people = interhuman_people(scene.people);
            r.frames += people[0].rows();
            write_interhuman_scene(groups, std::to_string(i + 1), people, scene.captions);
          }
        }
        long d = (done += last - first);
        if (options.progress) {
          std::lock_guard<std::mutex> lock(mutex);
          double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          options.progress({d, total, elapsed});
        }
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!failure) failure = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < options.threads; ++k) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);

  // Merge in chunk order.
  CorpusStats stats;
  stats.singles = counts[0];
  stats.pairs = counts[1];
  stats.groups = options.groups;
  stats.train_groups = options.train_groups;
  std::vector<std::string> split_ids[3][3];
  std::vector<double> sum(kHumanML3DFeatureDim, 0.0), sq(kHumanML3DFeatureDim, 0.0);
  double rows = 0;
  for (size_t c = 0; c < chunks.size(); ++c) {
    const int kind = chunks[c].first;
    const ChunkResult& r = results[c];
    auto& names = kind == kSingles ? stats.actions : kind == kPairs ? stats.interactions : stats.group_activities;
    for (const auto& [name, n] : r.names) names[name] += n;
    (kind == kSingles ? stats.single_frames : kind == kPairs ? stats.pair_frames : stats.group_frames) += r.frames;
    for (const auto& [i, split] : r.splits)
      split_ids[kind][split].push_back(kind == kSingles ? single_id(i) : std::to_string(i + 1));
    if (kind == kSingles) {
      for (int k = 0; k < kHumanML3DFeatureDim; ++k) {
        sum[k] += r.sum[k];
        sq[k] += r.sq[k];
      }
      rows += r.rows;
    }
  }
  const char* split_names[3] = {"train", "val", "test"};
  for (int s = 0; s < 3; ++s) {
    write_split((fs::path(hml) / (std::string(split_names[s]) + ".txt")).string(), split_ids[kSingles][s]);
    write_split((fs::path(ih) / "split" / (std::string(split_names[s]) + ".txt")).string(), split_ids[kPairs][s]);
    write_split((fs::path(groups) / "split" / (std::string(split_names[s]) + ".txt")).string(), split_ids[kGroups][s]);
    stats.split_sizes[std::string("humanml3d/") + split_names[s]] = static_cast<int>(split_ids[kSingles][s].size());
    stats.split_sizes[std::string("interhuman/") + split_names[s]] = static_cast<int>(split_ids[kPairs][s].size());
    stats.split_sizes[std::string("groups/") + split_names[s]] = static_cast<int>(split_ids[kGroups][s].size());
  }
  write_split((fs::path(ih) / "split" / "ignore_list.txt").string(), {});
  write_split((fs::path(groups) / "split" / "ignore_list.txt").string(), {});
  if (rows > 0) {
    NormalizationStats norm;
    norm.mean.resize(kHumanML3DFeatureDim);
    norm.std.resize(kHumanML3DFeatureDim);
    for (int k = 0; k < kHumanML3DFeatureDim; ++k) {
      double mean = sum[k] / rows, var = std::max(0.0, sq[k] / rows - mean * mean);
      norm.mean[k] = static_cast<float>(mean);
      norm.std[k] = std::max(static_cast<float>(std::sqrt(var)), 1e-2f);
    }
    norm.save((fs::path(hml) / "Mean.npy").string(), (fs::path(hml) / "Std.npy").string());
  }
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_file_atomic((out / "stats.json").string(), stats.to_json());
  return stats;
}

}  // namespace umf
