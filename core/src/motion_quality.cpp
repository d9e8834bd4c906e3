#include "umf/core/motion_quality.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "umf/error.h"
#include "umf/retarget/skeleton.h"

namespace umf {

namespace {
double horizontal(const glm::vec3& a, const glm::vec3& b) { return std::hypot(a.x - b.x, a.z - b.z); }

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = static_cast<size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// Share of transitions t -> t+1 in which either toe joint is down in both
// frames and moves faster than the rule's speed, both over the frame and over
// the centred window's mean.
double skating_ratio(const JointMotion& m, const SkatingRule& rule) {
  const int T = m.num_frames();
  const int half = std::max(1, static_cast<int>(std::lround(rule.window_s * m.fps))) / 2;
  int skating = 0;
  std::vector<char> skates(T - 1, 0);
  for (int foot : {kLeftFoot, kRightFoot}) {
    std::vector<double> speed(T - 1);
    for (int t = 0; t + 1 < T; ++t) speed[t] = horizontal(m.frames[t + 1][foot], m.frames[t][foot]) * m.fps;
    for (int t = 0; t + 1 < T; ++t) {
      const bool down = m.frames[t][foot].y < rule.contact_height_m && m.frames[t + 1][foot].y < rule.contact_height_m;
      if (!down || speed[t] <= rule.speed_m_s) continue;
      double sum = 0;
      int n = 0;
      for (int k = std::max(0, t - half); k <= std::min(T - 2, t + half); ++k, ++n) sum += speed[k];
      if (sum / n > rule.speed_m_s) skates[t] = 1;
    }
  }
  for (char s : skates) skating += s;
  return static_cast<double>(skating) / (T - 1);
}

// Maxima of d that stand at least `rise` above the lowest point on each side
// before a higher maximum.
int prominent_peaks(const std::vector<double>& d, double rise) {
  int peaks = 0;
  double low = d.empty() ? 0.0 : d[0], high = low;
  bool rising = true;  // looking for a peak after having seen `low`
  for (double v : d) {
    if (rising) {
      high = std::max(high, v);
      if (high - v >= rise && high - low >= rise) {
        ++peaks;
        rising = false;
        low = v;
      }
    } else {
      low = std::min(low, v);
      if (v - low >= rise) {
        rising = true;
        high = v;
      }
    }
  }
  return peaks;
}

void jerk_peak(const JointMotion& m, MotionQuality& q) {
  const int T = m.num_frames();
  std::vector<double> jerk(T - 3);
  const double scale = static_cast<double>(m.fps) * m.fps * m.fps;
  for (int t = 0; t + 3 < T; ++t) {
    double sum = 0;
    for (int j = 0; j < kNumJoints; ++j) {
      const glm::vec3 d3 = m.frames[t + 3][j] - 3.0f * m.frames[t + 2][j] + 3.0f * m.frames[t + 1][j] - m.frames[t][j];
      sum += glm::length(d3);
    }
    jerk[t] = sum / kNumJoints * scale;
  }
  const auto top = std::max_element(jerk.begin(), jerk.end());
  const double p95 = percentile(jerk, 0.95);
  q.jerk_peak_ratio = p95 > 0 ? *top / p95 : 1.0;
  q.jerk_peak_frame = static_cast<int>(top - jerk.begin()) + 1;  // the centre of the four frames
}
}  // namespace

MotionQuality measure_motion_quality(const JointMotion& m, const SkatingRule& rule) {
  const int T = m.num_frames();
  if (T < 6) throw InvalidArgument("motion quality needs at least 6 frames, got " + std::to_string(T));
  if (!(m.fps > 0.0f)) throw InvalidArgument("motion quality needs a positive fps");
  MotionQuality q;
  q.frames = T;
  q.fps = m.fps;
  double path = 0;
  std::vector<double> gap(T), lower_speed(T - 1), lift_l(T), lift_r(T);
  for (int t = 0; t < T; ++t) {
    const auto& f = m.frames[t];
    gap[t] = horizontal(f[kLeftAnkle], f[kRightAnkle]);
    lift_l[t] = f[kLeftAnkle].y;
    lift_r[t] = f[kRightAnkle].y;
    if (t + 1 < T) {
      const auto& g = m.frames[t + 1];
      path += horizontal(g[kPelvis], f[kPelvis]);
      const int lower = f[kLeftAnkle].y <= f[kRightAnkle].y ? kLeftAnkle : kRightAnkle;
      lower_speed[t] = horizontal(g[lower], f[lower]) * m.fps;
    }
  }
  const double seconds = (T - 1) / static_cast<double>(m.fps);
  q.body_speed_m_s = path / seconds;
  q.travel_m = horizontal(m.frames.back()[kPelvis], m.frames.front()[kPelvis]);
  q.skating_ratio = skating_ratio(m, rule);
  q.ankle_swing_m = percentile(gap, 0.95) - percentile(gap, 0.05);
  double sum = 0;
  for (double g : gap) sum += g;
  q.ankle_gap_m = sum / T;
  q.cadence_hz = prominent_peaks(gap, 0.05) / seconds;
  q.foot_lift_m = 0.5 * ((percentile(lift_l, 0.95) - percentile(lift_l, 0.05)) +
                         (percentile(lift_r, 0.95) - percentile(lift_r, 0.05)));
  q.stance_foot_speed_m_s = percentile(lower_speed, 0.5);
  jerk_peak(m, q);
  return q;
}

MotionQualitySummary summarize_motion_quality(const std::vector<MotionQuality>& figures) {
  MotionQualitySummary s;
  s.people = static_cast<int>(figures.size());
  if (figures.empty()) return s;
  auto& m = s.mean;
  for (const auto& q : figures) {
    m.frames += q.frames;
    m.body_speed_m_s += q.body_speed_m_s;
    m.travel_m += q.travel_m;
    m.skating_ratio += q.skating_ratio;
    m.ankle_swing_m += q.ankle_swing_m;
    m.ankle_gap_m += q.ankle_gap_m;
    m.cadence_hz += q.cadence_hz;
    m.foot_lift_m += q.foot_lift_m;
    m.stance_foot_speed_m_s += q.stance_foot_speed_m_s;
    m.jerk_peak_ratio += q.jerk_peak_ratio;
    s.jerk_peak_ratio_max = std::max(s.jerk_peak_ratio_max, q.jerk_peak_ratio);
  }
  const double n = static_cast<double>(figures.size());
  m.frames = static_cast<int>(m.frames / n);
  m.fps = figures[0].fps;
  for (double* v : {&m.body_speed_m_s, &m.travel_m, &m.skating_ratio, &m.ankle_swing_m, &m.ankle_gap_m,
                    &m.cadence_hz, &m.foot_lift_m, &m.stance_foot_speed_m_s, &m.jerk_peak_ratio})
    *v /= n;
  return s;
}

std::string MotionQualitySummary::to_json() const {
  nlohmann::ordered_json j;
  j["people"] = people;
  j["body_speed_m_s"] = mean.body_speed_m_s;
  j["travel_m"] = mean.travel_m;
  j["skating_ratio"] = mean.skating_ratio;
  j["ankle_swing_m"] = mean.ankle_swing_m;
  j["ankle_gap_m"] = mean.ankle_gap_m;
  j["cadence_hz"] = mean.cadence_hz;
  j["foot_lift_m"] = mean.foot_lift_m;
  j["stance_foot_speed_m_s"] = mean.stance_foot_speed_m_s;
  j["jerk_peak_ratio_mean"] = mean.jerk_peak_ratio;
  j["jerk_peak_ratio_max"] = jerk_peak_ratio_max;
  return j.dump();
}

}  // namespace umf
