// The gait cycle: footholds planned on the body path at mid-stance, stance
// feet held at their foothold (seen from the moving body), swing feet carried
// on an eased arc to the next foothold, arms swinging against the legs.
#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "choreography_detail.h"

namespace umf::choreo {

std::function<Pose(float)> gait_controller(const Body& body, const GaitParams& g, std::shared_ptr<const BodyPath> path,
                                           std::function<float(float)> activity) {
  return [body, g, path, activity](float t) {
    Pose p = stand_pose(body);
    const float a = std::clamp(activity(t), 0.0f, 1.0f);
    p.heading = path->heading(t);
    const float T = g.period, beta = g.stance;
    // Heading-frame speed for scaling the arm swing to the stride.
    glm::vec3 vel = path->to_local(path->position(t + 0.05f), t) - path->to_local(path->position(t - 0.05f), t);
    const float speed = glm::length(vel) / 0.1f;
    const float stride_half = std::max(0.5f * speed * beta * T, 0.06f);

    float hip_pitch = 0.0f;
    glm::vec3 neutral[2], hand_neutral[2];
    if (g.crawl) {
      hip_pitch = 1.35f;
      p.pelvis.y = 0.09f + 0.97f * body.thigh;
      const glm::vec3& hip = body.skeleton.offsets[kLeftHip];
      float hip_z = hip.y * std::sin(hip_pitch) + hip.z * std::cos(hip_pitch);
      float shoulder_forward = 0.95f * (body.rest[kLeftShoulder].y - body.rest[kPelvis].y);
      for (int i = 0; i < 2; ++i) {
        neutral[i] = {side_sign(i) * (body.foot_half_width + g.stance_width), 0.10f, hip_z - 0.9f * body.shin};
        hand_neutral[i] = {side_sign(i) * (body.shoulder_half_width + 0.02f), 0.035f, shoulder_forward};
      }
    } else {
      for (int i = 0; i < 2; ++i)
        neutral[i] = {side_sign(i) * (body.foot_half_width + 0.01f + g.stance_width), body.ankle_height,
                      body.ankle_z + 0.02f};
    }

    // Place of a limb at time t for the cycle with the given phase offset:
    // planted at its mid-stance foothold, or swinging between two footholds.
    auto limb = [&](const glm::vec3& n, float offset, float& swing_u) {
      float cyc = t / T + offset;
      float k = std::floor(cyc), phi = cyc - k;
      auto foothold = [&](float kk) { return path->to_world(n, (kk - offset + 0.5f * beta) * T); };
      if (phi < beta) {
        swing_u = -1.0f;
        return path->to_local(foothold(k), t);
      }
      float u = (phi - beta) / (1.0f - beta);
      swing_u = u;
      // Sinusoidal ease: zero speed at lift-off and landing, peak 1.57x the mean.
      glm::vec3 w = glm::mix(foothold(k), foothold(k + 1.0f), 0.5f - 0.5f * std::cos(kPi * u));
      return path->to_local(w, t);
    };

    const float offsets[2] = {g.phase_offset, g.phase_offset + 0.5f};
    float left_phase = t / T + offsets[0];
    left_phase -= std::floor(left_phase);
    for (int i = 0; i < 2; ++i) {
      float u;
      glm::vec3 target = limb(neutral[i], offsets[i], u);
      LegPose& leg = p.leg[i];
      if (u < 0.0f) {
        leg.planted = 1.0f;
        leg.foot_pitch = g.crawl ? 2.6f : 0.0f;
      } else {
        float lift = std::sin(kPi * u);
        target.y += g.step_height * a * lift;
        leg.planted = 0.0f;
        // Toes down after push-off, level again for the landing.
        leg.foot_pitch = g.crawl ? 2.6f : 0.3f * a * lift * (1.0f - u);
      }
      leg.ankle = target;
    }
    if (g.crawl) {
      for (int i = 0; i < 2; ++i) {
        float u;
        glm::vec3 target = limb(hand_neutral[i], offsets[1 - i], u);
        if (u >= 0.0f) target.y += 0.05f * a * std::sin(kPi * u);
        p.arm[i].reach = target;
        p.arm[i].reach_weight = 1.0f;
        p.arm[i].pole = {0.3f, 0.0f, -1.0f};
      }
      p.pelvis_tilt.x = hip_pitch;
      p.spine.x = 0.15f;
      p.neck.x = -1.0f;
      p.free_velocity = vel / 0.1f;
      return p;
    }

    // Walking keeps the pelvis highest at mid-stance; running lowest (it flies between steps).
    const float bob_sign = beta >= 0.5f ? 1.0f : -1.0f;
    p.pelvis.y = body.pelvis_height - 0.012f -
                 a * (g.crouch - bob_sign * g.bob * std::cos(4.0f * kPi * (left_phase - 0.5f * beta)));
    p.pelvis_tilt.x = 0.4f * g.lean * a;
    p.pelvis_tilt.y = 0.07f * a * std::sin(2.0f * kPi * (left_phase - 0.5f * beta));
    p.spine.x = 0.6f * g.lean * a;
    p.spine.y = -1.3f * p.pelvis_tilt.y;
    p.neck.x = -0.5f * g.lean * a;
    p.free_velocity = vel / 0.1f;
    const glm::vec3 bent = {0.06f, -0.96f * body.upper_arm, 0.75f * body.forearm};
    for (int i = 0; i < 2; ++i) {
      float swing = std::clamp((p.leg[1 - i].ankle.z - neutral[1 - i].z) / stride_half, -1.0f, 1.0f);
      glm::vec3 w = glm::mix(hanging_wrist(body), bent, g.elbow_bend);
      w.z += g.arm_swing * a * swing;
      w.y += 0.25f * g.arm_swing * a * swing * swing;
      p.arm[i].wrist = w;
    }
    return p;
  };
}

}  // namespace umf::choreo
