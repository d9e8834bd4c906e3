#include "umf/core/physics_check.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <thread>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "umf/core/features.h"
#include "umf/retarget/agent_separation.h"

namespace umf {

ClipPhysics measure_clip_physics(const MotionClip& clip) {
  ClipPhysics out;
  out.frames = clip.num_frames();
  const auto& parents = smpl_parents();
  std::vector<JointMotion> people;
  for (const auto& f : clip.people) people.push_back(positions_from_features(f, clip.fps));
  const float dt = 1.0f / clip.fps;
  const int foot_joints[4] = {kLeftAnkle, kLeftFoot, kRightAnkle, kRightFoot};

  for (size_t k = 0; k < people.size(); ++k) {
    const auto& m = people[k];
    const auto& features = clip.people[k];
    const int T = m.num_frames();
    std::vector<float> lengths(T);
    for (int j = 1; j < kNumJoints; ++j) {
      for (int t = 0; t < T; ++t) lengths[t] = glm::length(m.frames[t][j] - m.frames[t][parents[j]]);
      std::vector<float> sorted = lengths;
      std::nth_element(sorted.begin(), sorted.begin() + T / 2, sorted.end());
      float median = sorted[T / 2];
      for (float l : lengths) out.bone_drift_m = std::max(out.bone_drift_m, static_cast<double>(std::abs(l - median)));
    }
    for (int t = 0; t < T; ++t) {
      for (const auto& p : m.frames[t])
        out.ground_penetration_m = std::max(out.ground_penetration_m, static_cast<double>(-p.y));
      if (t + 1 < T) {
        const float* contacts = features.row(t) + kContactsOffset;
        for (int c = 0; c < 4; ++c) {
          if (contacts[c] < 0.5f) continue;
          glm::vec3 d = m.frames[t + 1][foot_joints[c]] - m.frames[t][foot_joints[c]];
          out.foot_slide_sum_m += std::sqrt(d.x * d.x + d.z * d.z);
          ++out.contact_frames;
        }
      }
      if (t + 3 < T) {
        for (int j = 0; j < kNumJoints; ++j) {
          glm::vec3 d3 = m.frames[t + 3][j] - 3.0f * m.frames[t + 2][j] + 3.0f * m.frames[t + 1][j] - m.frames[t][j];
          out.jerk_sum += glm::length(d3) / (dt * dt * dt);
          ++out.jerk_samples;
        }
      }
    }
  }
  if (people.size() > 1) {
    for (int t = 0; t < out.frames; ++t) {
      double deepest = 0.0;
      for (size_t a = 0; a < people.size(); ++a)
        for (size_t b = a + 1; b < people.size(); ++b) {
          deepest = std::max(deepest, capsule_overlap(people[a].frames[t], people[b].frames[t]));
          const double gap = trunk_gap(people[a].frames[t], people[b].frames[t]);
          out.closest_trunk_gap_m = std::min(out.closest_trunk_gap_m, gap);
          if (b >= 2) out.closest_later_gap_m = std::min(out.closest_later_gap_m, gap);
        }
      out.interpenetration_sum_m += deepest;
      out.interpenetration_max_m = std::max(out.interpenetration_max_m, deepest);
      if (deepest > 0.05) ++out.deep_contact_frames;
      ++out.interpenetration_frames;
    }
  }
  out.ground_penetration_m = std::max(0.0, out.ground_penetration_m);
  return out;
}

PhysicsReport summarize_physics(const std::vector<MotionClip>& clips, int threads,
                                const std::function<void(int, int)>& progress) {
  std::vector<ClipPhysics> per_clip(clips.size());
  std::atomic<size_t> next{0};
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  auto work = [&]() {
    for (size_t i = next++; i < clips.size(); i = next++) {
      per_clip[i] = measure_clip_physics(clips[i]);
      int d = ++done;
      if (progress && (d % 256 == 0 || d == static_cast<int>(clips.size()))) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(d, static_cast<int>(clips.size()));
      }
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < std::max(1, threads); ++i) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();

  PhysicsReport r;
  r.clips = static_cast<int>(clips.size());
  if (!clips.empty()) r.fps = clips[0].fps;
  double slide = 0, jerk = 0, inter = 0;
  long jerk_n = 0, inter_frames = 0, deep = 0;
  for (size_t i = 0; i < clips.size(); ++i) {
    const auto& c = per_clip[i];
    r.people += static_cast<int>(clips[i].people.size());
    r.frames += c.frames;
    r.bone_drift_mean_m += c.bone_drift_m;
    r.bone_drift_max_m = std::max(r.bone_drift_max_m, c.bone_drift_m);
    slide += c.foot_slide_sum_m;
    r.contact_frames += c.contact_frames;
    r.ground_penetration_mean_m += c.ground_penetration_m;
    r.ground_penetration_max_m = std::max(r.ground_penetration_max_m, c.ground_penetration_m);
    inter += c.interpenetration_sum_m;
    inter_frames += c.interpenetration_frames;
    deep += c.deep_contact_frames;
    r.interpenetration_max_m = std::max(r.interpenetration_max_m, c.interpenetration_max_m);
    jerk += c.jerk_sum;
    jerk_n += c.jerk_samples;
  }
  if (r.clips > 0) {
    r.bone_drift_mean_m /= r.clips;
    r.ground_penetration_mean_m /= r.clips;
  }
  r.foot_slide_m_per_frame = r.contact_frames > 0 ? slide / r.contact_frames : 0.0;
  r.interpenetration_mean_m = inter_frames > 0 ? inter / inter_frames : 0.0;
  r.deep_contact_fraction = inter_frames > 0 ? static_cast<double>(deep) / inter_frames : 0.0;
  r.jerk_mean = jerk_n > 0 ? jerk / jerk_n : 0.0;
  std::vector<double> gaps, later_gaps;
  for (const auto& c : per_clip) {
    if (std::isfinite(c.closest_trunk_gap_m)) gaps.push_back(c.closest_trunk_gap_m);
    if (std::isfinite(c.closest_later_gap_m)) later_gaps.push_back(c.closest_later_gap_m);
  }
  auto quantile = [](std::vector<double>& v, double q) {
    std::sort(v.begin(), v.end());
    return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
  };
  r.multi_person_clips = static_cast<int>(gaps.size());
  if (!gaps.empty()) {
    r.trunk_gap_p5_m = quantile(gaps, 0.05);
    r.trunk_gap_median_m = quantile(gaps, 0.5);
  }
  r.group_clips = static_cast<int>(later_gaps.size());
  if (!later_gaps.empty()) {
    r.later_gap_min_m = quantile(later_gaps, 0.0);
    r.later_gap_p1_m = quantile(later_gaps, 0.01);
  }
  return r;
}

std::vector<std::string> PhysicsReport::failures(const PhysicsThresholds& limits) const {
  std::vector<std::string> out;
  char line[200];
  if (bone_drift_mean_m > limits.bone_drift_m) {
    std::snprintf(line, sizeof line, "bone-length drift %.2f mm exceeds %.2f mm", bone_drift_mean_m * 1e3,
                  limits.bone_drift_m * 1e3);
    out.push_back(line);
  }
  if (foot_slide_m_per_frame > limits.foot_slide_m_per_frame) {
    std::snprintf(line, sizeof line, "foot sliding %.2f cm/frame exceeds %.2f cm/frame", foot_slide_m_per_frame * 1e2,
                  limits.foot_slide_m_per_frame * 1e2);
    out.push_back(line);
  }
  if (ground_penetration_mean_m > limits.ground_penetration_m) {
    std::snprintf(line, sizeof line, "ground penetration %.2f cm exceeds %.2f cm", ground_penetration_mean_m * 1e2,
                  limits.ground_penetration_m * 1e2);
    out.push_back(line);
  }
  return out;
}

std::string PhysicsReport::to_json() const {
  nlohmann::json j = {{"clips", clips},
                      {"people", people},
                      {"frames", frames},
                      {"fps", fps},
                      {"bone_drift_mean_mm", bone_drift_mean_m * 1e3},
                      {"bone_drift_max_mm", bone_drift_max_m * 1e3},
                      {"foot_slide_cm_per_contact_frame", foot_slide_m_per_frame * 1e2},
                      {"contact_frames", contact_frames},
                      {"ground_penetration_mean_cm", ground_penetration_mean_m * 1e2},
                      {"ground_penetration_max_cm", ground_penetration_max_m * 1e2},
                      {"interpenetration_mean_cm", interpenetration_mean_m * 1e2},
                      {"interpenetration_max_cm", interpenetration_max_m * 1e2},
                      {"deep_contact_fraction", deep_contact_fraction},
                      {"multi_person_clips", multi_person_clips},
                      {"closest_trunk_gap_p5_cm", trunk_gap_p5_m * 1e2},
                      {"closest_trunk_gap_median_cm", trunk_gap_median_m * 1e2},
                      {"group_clips", group_clips},
                      {"closest_later_gap_min_cm", later_gap_min_m * 1e2},
                      {"closest_later_gap_p1_cm", later_gap_p1_m * 1e2},
                      {"jerk_mean_m_per_s3", jerk_mean}};
  return j.dump(2);
}

std::string PhysicsReport::to_table() const {
  char buf[1600];
  std::snprintf(buf, sizeof buf,
                "clips %d, people %d, frames %ld at %.0f fps\n"
                "  bone-length drift        mean %.3f mm   worst clip %.3f mm\n"
                "  foot sliding in contact  %.3f cm/frame over %ld contact frames\n"
                "  ground penetration       mean %.2f cm   worst clip %.2f cm\n"
                "  penetration between people  mean %.2f cm   worst %.2f cm   frames over 5 cm %.1f%%\n"
                "  jerk                     %.1f m/s^3\n",
                clips, people, frames, fps, bone_drift_mean_m * 1e3, bone_drift_max_m * 1e3,
                foot_slide_m_per_frame * 1e2, contact_frames, ground_penetration_mean_m * 1e2,
                ground_penetration_max_m * 1e2, interpenetration_mean_m * 1e2, interpenetration_max_m * 1e2,
                deep_contact_fraction * 100.0, jerk_mean);
  std::string table = buf;
  if (multi_person_clips > 0) {
    std::snprintf(buf, sizeof buf, "  closest trunk gap per scene  5%% of scenes under %.1f cm   median %.1f cm\n",
                  trunk_gap_p5_m * 1e2, trunk_gap_median_m * 1e2);
    table += buf;
  }
  if (group_clips > 0) {
    std::snprintf(buf, sizeof buf, "  closest gap to a third or later person  least %.1f cm   1%% of scenes under %.1f cm\n",
                  later_gap_min_m * 1e2, later_gap_p1_m * 1e2);
    table += buf;
  }
  return table;
}

}  // namespace umf
