"""The detectors of samples/motion_check.py on motions whose answer is known:
a figure that walks, stands, claps, raises a hand, kicks, jumps, sits, turns
or bows, pairs that shake hands, hug or high-five, and people who overlap.
Needs numpy only: neither the built module nor the CLI."""
import importlib.util
import json
import math
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("motion_check", ROOT / "samples" / "motion_check.py")
mc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mc)
J = mc.J
FPS = 20.0

from standing_pose import STAND  # noqa: E402


def rotation(heading):
    c, s = math.cos(heading), math.sin(heading)
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def standing(frames=60, heading=0.0, at=(0.0, 0.0)):
    """frames x 22 x 3, turned by heading about the vertical (0 faces +z) and placed at (x, z)."""
    rest = np.array([STAND[name] for name in sorted(J, key=J.get)], dtype=np.float64)
    turned = rest @ rotation(heading)
    turned[:, 0] += at[0]
    turned[:, 2] += at[1]
    return np.repeat(turned[None], frames, axis=0)


def walking(metres=2.0, frames=60, heading=0.0):
    p = standing(frames, heading)
    direction = np.array([math.sin(heading), 0.0, math.cos(heading)])
    return p + np.linspace(0.0, metres, frames)[:, None, None] * direction


def detect(name, p):
    return mc.PERSON_DETECTORS[name](p, FPS)


def test_a_walking_clip_walks_and_does_not_sit_and_a_standing_one_does_not_walk():
    walk = walking(2.0)
    assert detect("walk", walk).passed and detect("walk", walk).value == pytest.approx(2.0)
    assert not detect("sit", walk).passed
    assert not detect("walk", standing()).passed
    assert not detect("run", walk).passed  # 2 m in 3 s
    assert detect("run", walking(9.0)).passed  # 9 m in 3 s
    backwards = walking(1.5, heading=math.pi)
    assert detect("walk", backwards).passed and not detect("turn", backwards).passed


def test_walking_measures_the_pelvis_in_any_direction():
    for heading in (0.0, 1.3, -2.4):
        assert detect("walk", walking(1.5, heading=heading)).passed
        assert not detect("walk", walking(0.6, heading=heading)).passed


def clapping(claps=3, frames=80):
    """Wrists in front of the chest closing and opening `claps` times."""
    p = standing(frames)
    t = np.linspace(0.0, 1.0, frames)
    half = 0.01 + 0.24 * (0.5 + 0.5 * np.cos(2 * math.pi * claps * t))  # 0.25 .. 0.01 m, apart at the start
    for side, sign in (("left", 1.0), ("right", -1.0)):
        p[:, J[f"{side}_wrist"]] = np.stack([sign * half, np.full(frames, 1.25), np.full(frames, 0.35)], axis=1)
    return p


def test_a_clap_clip_claps_and_standing_does_not():
    assert detect("clap", clapping(3)).passed and detect("clap", clapping(3)).value >= 2
    assert not detect("clap", clapping(1)).passed  # one meeting is not a clap
    assert not detect("clap", standing()).passed
    behind = clapping(3)
    behind[:, [J["left_wrist"], J["right_wrist"]], 2] = -0.3  # behind the back
    assert not detect("clap", behind).passed


def test_a_raised_right_hand_waves_right_not_left():
    p = standing()
    p[20:50, J["right_wrist"], 1] = 1.8
    assert detect("wave_right", p).passed and detect("wave", p).passed
    assert not detect("wave_left", p).passed
    assert not detect("raise_hands", p).passed
    assert detect("wave_right", p).frame == 20
    p[20:50, J["left_wrist"], 1] = 1.8
    assert detect("raise_hands", p).passed


def test_a_brief_raise_is_not_a_wave():
    p = standing()
    p[20:24, J["left_wrist"], 1] = 1.8  # 4 of 60 frames
    assert not detect("wave_left", p).passed


def test_a_kick_is_the_named_leg_and_goes_forward():
    kick = standing()
    kick[30:36, J["left_ankle"]] += (0.0, 0.45, 0.4)
    assert detect("kick_left", kick).passed and not detect("kick_right", kick).passed
    back_kick = standing()
    back_kick[30:36, J["left_ankle"]] += (0.0, 0.45, -0.4)
    assert not detect("kick_left", back_kick).passed


def test_a_jump_leaves_the_ground_and_a_tiptoe_does_not():
    jump = standing()
    jump[25:35, :, 1] += 0.3
    assert detect("jump", jump).passed and detect("jump", jump).frame == 25
    heels_down = standing()
    heels_down[25:35, J["pelvis"], 1] += 0.15  # pelvis up, feet on the floor
    assert not detect("jump", heels_down).passed


def test_sitting_and_crouching_lower_the_pelvis():
    sit = standing()
    sit[30:, J["pelvis"], 1] = 0.3
    assert detect("sit", sit).passed and detect("crouch", sit).passed
    crouch = standing()
    crouch[30:, J["pelvis"], 1] = 0.68
    assert detect("crouch", crouch).passed and not detect("sit", crouch).passed
    assert not detect("sit", standing()).passed and not detect("crouch", standing()).passed


def test_turning_around_turns_and_a_quarter_turn_does_not():
    frames = 60
    for total, expected in ((math.pi, True), (math.pi / 2, False)):
        p = np.stack([standing(1, heading=h)[0] for h in np.linspace(0.0, total, frames)])
        found = detect("turn", p)
        assert found.passed == expected
        assert found.value == pytest.approx(math.degrees(total), abs=8.0)  # from the first 5 frames' median


def test_a_bow_leans_the_torso_forward():
    bow = standing()
    upper = [J[n] for n in ("spine3", "neck", "head", "left_collar", "right_collar", "left_shoulder",
                            "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist")]
    pelvis = bow[0, J["pelvis"]]
    a = math.radians(50)  # the upper body rotated forward (+z) about the pelvis
    about_x = np.array([[1, 0, 0], [0, math.cos(a), math.sin(a)], [0, -math.sin(a), math.cos(a)]])
    bow[30:45, upper] = (bow[30:45, upper] - pelvis) @ about_x + pelvis
    assert detect("bow", bow).passed
    assert not detect("bow", standing()).passed


def pair(distance=0.9):
    """Two people facing each other across `distance` metres along z."""
    return standing(), standing(heading=math.pi, at=(0.0, distance))


def test_a_handshake_brings_the_right_hands_together():
    a, b = pair()
    assert not mc.detect_handshake(a, b, FPS).passed
    meet = np.array([-0.05, 1.0, 0.45])
    a[20:40, J["right_wrist"]] = meet
    b[20:40, J["right_wrist"]] = meet + (0.0, 0.0, 0.05)
    assert mc.detect_handshake(a, b, FPS).passed


def test_a_hug_puts_a_hand_on_the_others_back():
    a, b = pair(0.35)
    assert not mc.detect_hug(a, b, FPS).passed  # close, hands at the sides
    a[:, J["right_wrist"]] = b[:, J["spine3"]] + (0.0, 0.0, 0.12)
    b[:, J["left_wrist"]] = a[:, J["spine3"]] + (0.0, 0.0, -0.12)
    assert mc.detect_hug(a, b, FPS).passed
    far_a, far_b = pair(1.0)
    far_a[:, J["right_wrist"]] = far_b[:, J["spine3"]]
    far_b[:, J["left_wrist"]] = far_a[:, J["spine3"]]
    assert not mc.detect_hug(far_a, far_b, FPS).passed  # arms reach, pelvises far apart


def test_a_high_five_meets_above_the_shoulders():
    a, b = pair()
    a[20:30, J["right_wrist"]] = (-0.1, 1.7, 0.45)
    b[20:30, J["left_wrist"]] = (-0.1, 1.7, 0.5)
    assert mc.detect_high_five(a, b, FPS).passed
    low_a, low_b = pair()
    low_a[20:30, J["right_wrist"]] = (-0.1, 1.1, 0.45)
    low_b[20:30, J["left_wrist"]] = (-0.1, 1.1, 0.5)
    assert not mc.detect_high_five(low_a, low_b, FPS).passed  # the hands meet below the shoulders


def test_two_overlapping_people_are_flagged():
    apart = [standing(at=(0.0, 0.0)), standing(at=(1.0, 0.0))]
    together = [standing(at=(0.0, 0.0)), standing(at=(0.1, 0.0))]
    assert not mc.overlaps(apart) and mc.min_pelvis_distance(apart) == pytest.approx(1.0)
    assert mc.overlaps(together) and mc.min_pelvis_distance(together) == pytest.approx(0.1)
    assert not mc.overlaps([standing()]) and mc.min_pelvis_distance([standing()]) is None


def test_a_scene_is_measured_without_the_module():
    entry = {"prompt": "x", "agents": 2, "seconds": 3, "actions": ["walk", "handshake"]}
    record = mc.measure_scene(entry, [walking(2.0), standing(at=(0.1, 0.0))], FPS, gait=None)
    assert record["people"][0]["actions"]["walk"]["passed"]
    assert not record["people"][1]["actions"]["walk"]["passed"]
    assert record["overlap"] and "handshake" in record["pair"]
    summary = mc.summarize_prompt("groups", entry, [{"seed": 1, **record}])
    assert summary["action_rates"]["walk"] == 0.5 and summary["people_share_mean"] == 0.5
    assert summary["scenes_meeting"] == 0
    json.dumps(summary)


def test_compound_order_follows_the_first_frames():
    actions = {"walk": {"passed": True, "frame": 10}, "wave": {"passed": True, "frame": 40}}
    assert mc.in_order(actions, ["walk", "wave"]) and not mc.in_order(actions, ["wave", "walk"])


def test_the_prompt_file_names_only_known_actions_and_meets_the_counts():
    prompts = mc.load_prompts()
    assert set(prompts) == set(mc.SET_NAMES)
    known = set(mc.PERSON_DETECTORS) | set(mc.PAIR_DETECTORS)
    for name, entries in prompts.items():
        for e in entries:
            assert set(e) >= {"prompt", "agents", "seconds", "actions"} and e["actions"]
            assert set(e["actions"]) <= known, e
    assert len(prompts["compound"]) >= 20 and all(len(e["actions"]) == 2 for e in prompts["compound"])
    assert all(3 <= e["agents"] <= 10 and e.get("every_person") for e in prompts["groups"])
    assert all(e["agents"] == 2 and set(e["actions"]) <= set(mc.PAIR_DETECTORS) for e in prompts["pairs"])
    chosen = mc.selected_prompts(prompts, mc.SET_NAMES, quick=True)
    assert [s for s, _ in chosen] == list(mc.SET_NAMES)


def test_no_prompt_is_written_verbatim_in_the_choreography_sources():
    sources = " ".join(p.read_text().lower() for p in (ROOT / "core" / "src" / "choreography").glob("*.cpp"))
    for entries in mc.load_prompts().values():
        for e in entries:
            assert e["prompt"].lower().rstrip(".") not in sources


def test_corpus_clips_are_the_locomotion_captions_span(tmp_path):
    root = tmp_path / "humanml3d"
    (root / "texts").mkdir(parents=True)
    (root / "new_joints").mkdir()
    clips = {"000000": ("a person walks forward.#a/DET#0#0", 40), "000001": ("a person waves.#a/DET#0#0", 40),
             "000002": ("someone jogs ahead, then waves.#a/DET#0.5#1.5", 60)}
    for clip_id, (line, frames) in clips.items():
        (root / "texts" / f"{clip_id}.txt").write_text(line + "\n")
        np.save(root / "new_joints" / f"{clip_id}.npy", walking(1.0, frames).astype(np.float32))
    found = mc.corpus_clips(tmp_path)
    assert [len(c) for c in found] == [40, 20]
    assert all(c.dtype == np.float32 and c.shape[1:] == (22, 3) for c in found)


def test_the_seed_and_set_flags():
    assert mc.seed_list("5") == [1, 2, 3, 4, 5] and mc.seed_list("2,7") == [2, 7]
    assert mc.chosen_sets("compound,pairs") == ["compound", "pairs"]
    with pytest.raises(Exception):
        mc.chosen_sets("compound,nope")
