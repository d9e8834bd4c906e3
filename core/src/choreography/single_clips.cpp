// Single-person clips: a body with its own proportions performing one to
// three actions in sequence, with captions that name them in order.
#include <algorithm>

#include "choreography_detail.h"
#include "umf/core/error.h"

namespace umf {

const std::vector<std::string>& single_action_names() {
  static const std::vector<std::string> names = {
      "walk", "jog", "run", "walk backwards", "sidestep", "turn", "jump in place", "jump forward", "hop on one leg",
      "squat", "sit down", "kneel", "lie down", "crawl", "wave", "clap", "point", "raise arms", "stretch", "bow",
      "punch", "kick", "throw", "pick up", "dance", "spin", "look around", "stumble", "balance on one leg", "idle"};
  return names;
}

uint64_t clip_seed(uint64_t corpus_seed, int kind, uint64_t index) {
  return choreo::mix_seed(choreo::mix_seed(corpus_seed, static_cast<uint64_t>(kind) + 1), index);
}

SingleClip generate_single_clip(uint64_t seed, float fps, const std::string& action) {
  using namespace choreo;
  const auto& names = single_action_names();
  if (!action.empty() && std::find(names.begin(), names.end(), action) == names.end())
    throw InvalidArgument("unknown action '" + action + "'");
  if (!(fps > 0.0f)) throw InvalidArgument("fps must be positive");
  Rng rng(seed);
  Body body = make_body(make_skeleton(random_proportions(rng)));

  std::vector<Action> actions;
  if (!action.empty()) {
    actions.push_back(make_single_action(action, body, rng));
  } else {
    float roll = rng.uniform();
    int count = roll < 0.45f ? 1 : roll < 0.8f ? 2 : 3;
    float total = 0.0f;
    for (int k = 0; k < count; ++k) {
      std::string name = rng.pick(names);
      if (name == "lie down" && k + 1 < count) name = "idle";  // lying ends a clip
      if (!actions.empty() && actions.back().name == name) continue;
      Action a = make_single_action(name, body, rng);
      if (!actions.empty() && total + a.duration > 9.0f) break;
      total += a.duration;
      actions.push_back(std::move(a));
    }
  }
  Timeline timeline;
  timeline.blend = 0.5f;
  float lead = rng.uniform(0.2f, 0.6f);
  timeline.actions.push_back(make_idle(body, rng, lead));
  timeline.actions.back().phrases.clear();
  for (auto& a : actions) timeline.actions.push_back(a);
  // The tail holds the last action's final pose (a person lying down stays down).
  Action hold;
  hold.name = "hold";
  hold.duration = std::max(0.3f, 2.0f - timeline.duration());
  const Action last = timeline.actions.back();
  hold.pose = [last](float) {
    Pose p = last.pose(last.duration);
    p.heading = 0.0f;
    return p;
  };
  timeline.actions.push_back(hold);
  const float duration = std::min(timeline.duration(), 10.0f);

  SingleClip clip;
  float t = lead;
  for (const auto& a : actions) {
    clip.segments.push_back({a.name, a.side, t, std::min(t + a.duration, duration)});
    t += a.duration;
  }
  auto poses = sample_timeline(timeline, fps, frame_count(duration, fps));
  clip.motion = integrate_motion(body, poses, fps, glm::vec3(0.0f), 0.0f);
  clip.captions = sequence_captions(actions, rng, 4);
  return clip;
}

}  // namespace umf
