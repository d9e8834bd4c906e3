"""The measures of samples/prompt_checks.py on motions whose answer is known: a
figure that walks, jumps, sits, raises a hand or kicks, and people at known
distances. Every check of every prompt set runs and returns a number and a verdict."""
import importlib.util
import math
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("prompt_checks", ROOT / "samples" / "prompt_checks.py")
pc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pc)
J = pc.J

from standing_pose import STAND  # noqa: E402


def standing(frames=60, heading=0.0, at=(0.0, 0.0)):
    """frames x 22 x 3, turned by heading about the vertical (0 faces +z) and placed at (x, z)."""
    rest = np.array([STAND[name] for name in sorted(J, key=J.get)], dtype=np.float64)
    c, s = math.cos(heading), math.sin(heading)
    turned = rest @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])
    turned[:, 0] += at[0]
    turned[:, 2] += at[1]
    return np.repeat(turned[None], frames, axis=0)


def travelling(p, metres, heading=0.0):
    """The figure moved by `metres` along its facing over the clip."""
    out = p.copy()
    direction = np.array([math.sin(heading), 0.0, math.cos(heading)])
    out += np.linspace(0.0, metres, len(p))[:, None, None] * direction
    return out


@pytest.mark.parametrize("heading", [0.0, 1.2, -2.5])
def test_walking_forward_and_backward_is_measured_along_the_facing(heading):
    ahead = travelling(standing(heading=heading), 2.0, heading)
    behind = travelling(standing(heading=heading), -0.8, heading)
    assert pc.forward_travel(ahead) == pytest.approx(2.0, abs=1e-6)
    assert pc.forward_travel(behind) == pytest.approx(-0.8, abs=1e-6)
    name, check = pc.moves_forward(1.0)
    assert check([ahead])[1] and not check([behind])[1]
    sideways = travelling(standing(heading=heading), 2.0, heading + math.pi / 2)
    assert abs(pc.forward_travel(sideways)) < 1e-6


def test_a_jump_rises_and_sitting_drops_the_pelvis():
    p = standing()
    jump = p.copy()
    jump[25:35, :, 1] += 0.3
    assert pc.pelvis_rise(jump) == pytest.approx(0.3)
    assert pc.RISES[1]([jump])[1] and not pc.RISES[1]([p])[1]
    sit = p.copy()
    sit[30:, J["pelvis"], 1] = 0.3
    assert pc.pelvis_drop_ratio(sit) == pytest.approx(0.3 / 0.95)
    assert pc.SITS[1]([sit])[1] and not pc.SITS[1]([p])[1]


def test_a_raised_hand_and_a_kick_are_the_named_side():
    p = standing()
    p[20:50, J["left_wrist"], 1] = 1.8  # 30 of 60 frames above the shoulder
    assert pc.hand_above_shoulder(p, "left") == pytest.approx(0.5)
    assert pc.hand_above_shoulder(p, "right") == 0.0
    assert pc.raises_hand("left")[1]([p])[1] and not pc.raises_hand("right")[1]([p])[1]
    kick = standing()
    kick[30:36, J["right_ankle"], 1] += 0.4
    assert pc.ankle_lift(kick, "right") == pytest.approx(0.4)
    assert pc.lifts_ankle("right")[1]([kick])[1] and not pc.lifts_ankle("left")[1]([kick])[1]


def test_distances_between_people():
    a = standing(at=(0.0, 0.0))
    b = standing(heading=math.pi, at=(0.0, 0.7))
    assert pc.min_pelvis_distance([a, b]) == pytest.approx(0.7)
    assert pc.APART[1]([a, b])[1]
    assert not pc.APART[1]([a, b, standing(at=(0.2, 0.0))])[1]
    # Face to face, each right wrist hangs on its own right: 0.44 m across and 0.7 m ahead of the other.
    assert pc.right_hands_distance([a, b]) == pytest.approx(math.hypot(0.44, 0.7))
    assert not pc.HANDS_MEET[1]([a, b])[1]
    third = travelling(standing(heading=math.pi, at=(0.0, 3.0)), 1.5, math.pi)
    assert pc.approach_to_first_two([a, b, third]) == pytest.approx(1.5)


def test_feet_on_the_ground():
    p = standing()
    assert pc.ground_offset(p) == pytest.approx(0.02)
    p[:, :, 1] += 0.5
    assert pc.ground_offset(p) == pytest.approx(0.52)


@pytest.mark.parametrize("set_name", sorted(pc.SETS))
def test_every_check_of_every_set_gives_a_number_and_a_verdict(set_name):
    rng = np.random.default_rng(0)
    cases = pc.SETS[set_name]
    assert len(cases) >= 13 and len({c[0] for c in cases}) == len(cases)
    for prompt, agents, seconds, checks in cases:
        assert 1 <= agents <= 10 and 1 <= seconds <= 10, prompt
        motion = [standing(heading=rng.uniform(-3, 3), at=(2.0 * k, 0.0)) + rng.normal(0, 0.05, (60, 22, 3))
                  for k in range(agents)]
        for name, check in checks + [pc.GROUND]:
            value, passed = check(motion)
            assert math.isfinite(value) and passed in (True, False), (prompt, name)
