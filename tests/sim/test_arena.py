"""The box-collecting arena: what the rover's physics, the camera and collection guarantee."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.arena import OBSERVATIONS, WHEELS, Arena, Pose, wrap_angle
from sim.tutors import COMMANDS, CollectorTutor

FAR_BOX = (0.2, 0.2)  # a box out of the way of a rover driving about the middle of the arena


def place(rover: tuple[float, float, float], box: tuple[float, float] = FAR_BOX, **kw) -> Arena:
    arena = Arena(**kw)
    arena.reset(options={"rover": rover, "box": box})
    return arena


def drive(arena: Arena, command: tuple[float, float], steps: int) -> list[tuple]:
    return [arena.step(command) for _ in range(steps)]


def along_and_across(start: Pose, end: Pose) -> tuple[float, float]:
    """How far ``end`` is from ``start`` ahead of, and to the left of, ``start``'s heading (metres)."""
    dx, dy = end.x - start.x, end.y - start.y
    c, s = math.cos(start.heading), math.sin(start.heading)
    return dx * c + dy * s, -dx * s + dy * c


def rover_extent(arena: Arena) -> tuple[float, float, float, float]:
    """The bounding box ``(left, bottom, right, top)`` in metres of the rover's chassis and whiskers as simulated."""
    boxes = [shape.cache_bb() for shape in arena._rover.shapes]
    assert len(boxes) == 3  # the chassis and two whiskers
    return (min(b.left for b in boxes) / 100, min(b.bottom for b in boxes) / 100,
            max(b.right for b in boxes) / 100, max(b.top for b in boxes) / 100)


def exact_camera(**kw) -> Arena:
    """An arena whose camera gives exact geometry (no detection error)."""
    kw.setdefault("camera_noise", 0.0)
    return Arena(**kw)


def camera(rover: tuple[float, float, float], target: tuple[float, float]) -> tuple[float, float]:
    """The (distance in pixels, angle positive to the left) the camera should report, by hand geometry."""
    x, y, heading = rover
    dx, dy = target[0] - x, target[1] - y
    angle = math.atan2(dy, dx) - heading
    angle = (angle + math.pi) % (2 * math.pi) - math.pi
    return math.hypot(dx, dy) * 240.0, angle


def state(arena: Arena) -> tuple:
    return arena.pose, arena.box_position, arena.steps, arena.boxes, arena.time_s, arena.command


def blue_contains(x: float, y: float) -> bool:
    return 0.0 <= x <= 0.5 and 1.5 <= y <= 2.0


# -- physics ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("heading", [0.0, 0.3, math.pi / 2, -2.5])
def test_straight_command_drives_straight_ahead_at_top_speed(heading):
    arena = place((1.0, 1.0, heading))
    start = arena.pose
    drive(arena, (100, 100), 16)  # 4 s
    ahead, lateral = along_and_across(start, arena.pose)
    assert abs(wrap_angle(arena.pose.heading - heading)) < 0.01
    assert abs(lateral) < 0.01
    assert ahead == pytest.approx(4 * 0.17, rel=0.05)
    assert arena.time_s == pytest.approx(4.0)


@pytest.mark.parametrize("command, sign", [((-50, 50), 1), ((50, -50), -1)])
def test_opposite_commands_turn_in_place(command, sign):
    heading = 0.3
    arena = place((1.0, 1.0, heading))
    turned, previous = 0.0, heading
    for _ in range(8):  # 2 s
        arena.step(command)
        turned += wrap_angle(arena.pose.heading - previous)  # unwrapped: the rover turns more than pi
        previous = arena.pose.heading
        assert math.hypot(arena.pose.x - 1.0, arena.pose.y - 1.0) < 0.01
    # each wheel at 50% of 0.17 m/s in opposite directions, 10.5 cm apart: w = (v_r - v_l) / track
    rate = (0.5 * 0.17 - (-0.5 * 0.17)) / 0.105
    assert sign * turned == pytest.approx(rate * arena.time_s, rel=0.05)


@pytest.mark.parametrize("rover", [(1.0, 1.0, 0.0), (1.0, 1.0, math.pi / 2), (1.0, 1.0, math.pi), (1.0, 1.0, -math.pi / 2),
                                   (1.0, 1.0, math.pi / 4), (0.4, 1.2, 2.6)])
def test_walls_hold_the_rover_and_its_whiskers(rover):
    arena = place(rover, box=(1.5, 0.2))  # not on the way
    for _ in range(40):  # 10 s at 0.17 m/s: far more than the way to the wall
        arena.step((100, 100))
        left, bottom, right, top = rover_extent(arena)
        assert 0.0 <= left and right <= 2.0 and 0.0 <= bottom and top <= 2.0
    # the rover did reach the wall (the whiskers are against it, not somewhere in the middle)
    assert min(left, bottom, 2.0 - right, 2.0 - top) < 0.03


def test_a_pushed_box_moves_forward_with_the_rover():
    front = 0.5 + Arena.ROVER_LENGTH / 2 + Arena.WHISKER_LENGTH  # x of the whiskers' tips
    box = (front + Arena.BOX_SIZE / 2 + 0.01, 1.0)  # just ahead of the whiskers, centred between them
    arena = place((0.5, 1.0, 0.0), box=box)
    drive(arena, (100, 100), 16)
    bx, by = arena.box_position
    pushed = bx - box[0]
    assert pushed > 0.4  # 0.68 m driven; the box, met after a few cm, went most of the way
    assert abs(by - box[1]) < 0.02
    # it is held between the whiskers, against the chassis front: it moved with the rover
    assert bx - arena.pose.x == pytest.approx(Arena.ROVER_LENGTH / 2 + Arena.BOX_SIZE / 2, abs=0.01)


def test_a_box_not_touched_stays_put():
    arena = place((1.0, 1.0, 0.0), box=(1.0, 1.5))
    drive(arena, (100, 100), 8)
    assert arena.box_position == (1.0, 1.5)


# -- camera ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("rover, box", [
    ((1.0, 1.0, 0.4), (1.3, 1.2)),  # ahead, a little to the left
    ((1.0, 1.0, 0.0), (1.2, 0.8)),  # ahead, to the right
    ((1.0, 1.0, math.pi / 2), (0.8, 1.4)),  # ahead-left, blue in front too
    ((1.0, 1.0, 3.0), (0.6, 0.9)),  # across the +-pi cut: bearing -2.90 rad, heading 3.0: angle +0.39
    ((1.6, 0.4, -2.0), (1.3, 0.2)),
])
def test_camera_reports_objects_in_front_with_hand_geometry(rover, box):
    arena = exact_camera()
    obs, _ = arena.reset(options={"rover": rover, "box": box})
    distance, angle = camera(rover, box)
    assert abs(angle) < math.pi / 2  # the cases are chosen so
    assert obs["green_distance"] == pytest.approx(distance, rel=1e-9)
    assert obs["green_angle"] == pytest.approx(angle, abs=1e-9)
    blue_distance, blue_angle = camera(rover, (0.25, 1.75))
    if abs(blue_angle) < math.pi / 2:
        assert obs["blue_distance"] == pytest.approx(blue_distance, rel=1e-9)
        assert obs["blue_angle"] == pytest.approx(blue_angle, abs=1e-9)
    else:
        assert "blue_distance" not in obs and "blue_angle" not in obs
    assert arena.observe() == obs


def test_camera_angle_is_positive_to_the_left():
    left = exact_camera().reset(options={"rover": (1.0, 1.0, 0.0), "box": (1.3, 1.1)})[0]
    right = exact_camera().reset(options={"rover": (1.0, 1.0, 0.0), "box": (1.3, 0.9)})[0]
    assert left["green_angle"] > 0 > right["green_angle"]
    assert left["green_angle"] == pytest.approx(-right["green_angle"])
    assert left["green_distance"] == pytest.approx(math.hypot(0.3, 0.1) * 240)


def test_camera_sees_the_blue_area_centre():
    obs, _ = exact_camera().reset(options={"rover": (1.0, 1.0, math.pi * 3 / 4), "box": (1.5, 0.5)})
    assert obs["blue_angle"] == pytest.approx(0.0, abs=1e-9)
    assert obs["blue_distance"] == pytest.approx(math.hypot(0.75, 0.75) * 240)
    assert "green_angle" not in obs and "green_distance" not in obs  # the box is straight behind


@pytest.mark.parametrize("box", [(0.7, 1.0), (1.0, 0.5), (1.0, 1.5), (0.6, 1.3)])
def test_box_behind_or_beside_is_not_seen(box):
    # rover facing +x: behind is x < 1, exactly beside (angle +-pi/2) is not "in front" either
    obs, _ = exact_camera().reset(options={"rover": (1.0, 1.0, 0.0), "box": box})
    assert "green_distance" not in obs and "green_angle" not in obs


@pytest.mark.parametrize("offset, seen", [(-0.02, True), (0.02, False)])
@pytest.mark.parametrize("heading", [0.0, 1.0, math.pi, -2.0])
@pytest.mark.parametrize("side", [1, -1])
def test_field_of_view_is_the_half_plane_in_front(offset, seen, heading, side):
    a = heading + side * (math.pi / 2 + offset)
    box = (1.0 + 0.4 * math.cos(a), 1.0 + 0.4 * math.sin(a))
    obs, _ = exact_camera().reset(options={"rover": (1.0, 1.0, heading), "box": box})
    assert ("green_angle" in obs) is seen and ("green_distance" in obs) is seen
    if seen:
        assert obs["green_angle"] == pytest.approx(side * (math.pi / 2 - 0.02))


def test_a_step_carries_zero_two_or_four_observations():
    arena = Arena()
    arena.reset(seed=3)
    rng = np.random.default_rng(3)
    sizes = set()
    for _ in range(300):
        obs, *_ = arena.step(COMMANDS[int(rng.integers(len(COMMANDS)))])
        assert set(obs) <= set(OBSERVATIONS)
        for name in ("green", "blue"):
            assert (f"{name}_distance" in obs) == (f"{name}_angle" in obs)
        assert all(isinstance(v, float) and math.isfinite(v) for v in obs.values())
        sizes.add(len(obs))
    assert sizes == {0, 2, 4}


# -- determinism -----------------------------------------------------------------------------------------


def episode(arena: Arena, seed: int, steps: int = 400) -> list:
    """A collector's episode with a few random commands mixed in: everything the arena returns."""
    tutor, rng = CollectorTutor(), np.random.default_rng(seed)
    obs, info = arena.reset(seed=seed)
    out = [(obs, info)]
    for _ in range(steps):
        command = tutor(obs) if rng.random() < 0.8 else COMMANDS[int(rng.integers(len(COMMANDS)))]
        obs, reward, terminated, truncated, info = arena.step(command)
        out.append((obs, reward, terminated, truncated, info))
    return out


def test_same_seed_same_commands_same_trajectory():
    a, b = episode(Arena(), 7), episode(Arena(), 7)
    assert a == b  # exactly: poses, boxes (respawns drawn from the seed), observations
    assert a[-1][-1]["boxes"] >= 1  # the episode did draw respawn places


def test_reset_with_the_same_seed_replays_a_fresh_arena():
    arena = place((1.0, 1.7, math.pi / 2), box=(1.0, 1.85))
    drive(arena, (100, 100), 10)  # pushing the box into the top wall: large contact and traction impulses
    assert episode(arena, 0, 50) == episode(Arena(), 0, 50)


def test_different_seed_different_respawn_place():
    def respawn(seed):
        arena = Arena()
        arena.reset(seed=seed, options={"rover": (0.6, 1.75, math.pi), "box": (0.52, 1.75)})
        for _ in range(8):
            _, reward, *_ = arena.step((100, 100))
            if reward:
                return arena.box_position
        raise AssertionError("the box was not collected")

    assert respawn(1) == respawn(1)
    assert respawn(1) != respawn(2)
    places = {Arena().reset(seed=s, options={"random_box": True})[1]["box"]["x"] for s in range(5)}
    assert len(places) == 5


# -- collection and respawn ------------------------------------------------------------------------------


def check_respawn(x: float, y: float, rover: Pose, clearance: float = 0.30) -> None:
    assert 0.12 <= x <= 1.88 and 0.12 <= y <= 1.88
    assert not blue_contains(x, y)
    assert math.hypot(x - rover.x, y - rover.y) >= clearance


def test_a_box_pushed_into_the_blue_area_is_collected_and_respawned():
    arena = place((0.8, 1.75, math.pi), box=(0.55, 1.75))  # the box just outside the blue area's right edge
    for _ in range(10):
        before = arena.pose
        _, reward, terminated, _, info = arena.step((100, 100))
        if reward:
            break
        assert arena.boxes == 0 and not blue_contains(*arena.box_position)
    else:
        raise AssertionError("the box was not collected in 10 steps")
    assert reward == 1 and arena.boxes == 1 and info["boxes"] == 1 and not terminated
    assert arena.steps >= 4  # it had to be pushed there: 18 cm between the chassis and the box, 4.25 cm a step
    # the box was moved during the step, with the rover somewhere between where it started and ended
    moved = math.hypot(arena.pose.x - before.x, arena.pose.y - before.y)
    check_respawn(*arena.box_position, arena.pose, clearance=0.30 - moved)
    assert (info["box"]["x"], info["box"]["y"]) == arena.box_position
    _, reward, *_ = arena.step((0, 0))
    assert reward == 0 and arena.boxes == 1


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("rover", [(1.0, 1.0, 0.0), (0.75, 1.25, 0.0), (1.8, 0.2, 0.0), (0.2, 1.0, 0.0)])
def test_respawn_rule_with_the_rover_standing_still(seed, rover):
    # a box whose centre is on the blue area's edge is collected on the first sub-step, the rover at rest
    arena = Arena()
    arena.reset(seed=seed, options={"rover": rover, "box": (0.5, 1.5)})
    _, reward, *_ = arena.step((0, 0))
    assert reward == 1 and arena.boxes == 1
    assert arena.pose == Pose(*rover)
    check_respawn(*arena.box_position, arena.pose)


@pytest.mark.parametrize("rover", [(1.5, 0.5, 0.0), (0.6, 1.3, 0.0)])
def test_random_box_option_follows_the_respawn_rule(rover):
    arena, places = Arena(), []
    for seed in range(300):  # the blue area is about 8% of the floor: a rule ignored would show
        _, info = arena.reset(seed=seed, options={"rover": rover, "random_box": True})
        places.append((info["box"]["x"], info["box"]["y"]))
        check_respawn(*places[-1], arena.pose)
    xs, ys = zip(*places)
    assert min(xs) < 0.25 and max(xs) > 1.75 and min(ys) < 0.25 and max(ys) > 1.75  # anywhere on the floor


# -- bad input -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("action, message", [
    ((101, 0), r"left wheel .*\[-100, 100\]"),
    ((0, -100.5), r"right wheel .*\[-100, 100\]"),
    ((float("nan"), 0), r"left wheel .*nan"),
    ((0, float("inf")), r"right wheel .*inf"),
    ((True, 0), r"left wheel .*True"),
    ((0, "50"), r"right wheel"),
    ((50,), r"\(left, right\)"),
    ((50, 50, 50), r"\(left, right\)"),
    ({"left": 50}, r"wheels .*'left'"),
    ({"left": 50, "right": 50, "middle": 0}, r"wheels .*'middle'"),
    ({"left": 50, "rigth": 50}, r"wheels .*'rigth'"),
    ({"left": 50, "right": 200}, r"right wheel .*200"),
])
def test_bad_action_is_refused_and_changes_nothing(action, message):
    arena = Arena()
    arena.reset(seed=0)
    drive(arena, (100, 50), 3)
    before = state(arena)
    with pytest.raises(ValueError, match=message):
        arena.step(action)
    assert state(arena) == before
    arena.step((0, 0))  # and the arena goes on
    assert arena.steps == before[2] + 1


def test_good_actions_as_tuple_list_or_dict():
    arena = Arena()
    arena.reset()
    arena.step({"right": 100, "left": -100})
    assert arena.command == (-100.0, 100.0)
    arena.step([100, 100.0])
    assert arena.command == (100.0, 100.0)
    assert WHEELS == ("left", "right")


@pytest.mark.parametrize("options, message", [
    ({"boxes": (1.0, 1.0)}, "unknown reset option"),
    ({"rover": (1.0, 1.0, 0.0), "heading": 0.0}, "unknown reset option"),
    ({"rover": (2.5, 1.0, 0.0)}, "rover position .* outside"),
    ({"rover": (1.0, -0.1, 0.0)}, "rover position .* outside"),
    ({"rover": (0.01, 1.0, 0.0)}, "rover position .* outside"),  # the chassis would be in the wall
    ({"box": (1.0, 2.01)}, "box position .* outside"),
    ({"box": (0.0, 1.0)}, "box position .* outside"),
    ({"box": (float("nan"), 1.0)}, "box must be 2 finite numbers"),
])
def test_bad_reset_is_refused(options, message):
    arena = Arena()
    arena.reset()
    with pytest.raises(ValueError, match=message):
        arena.reset(options=options)


def test_reset_restores_the_start():
    arena = Arena()
    first = arena.reset(seed=0)
    drive(arena, (100, 80), 20)
    assert arena.reset(seed=0) == first
    assert arena.pose == Arena.START and arena.box_position == Arena.BOX_START
    assert arena.steps == 0 and arena.boxes == 0 and arena.time_s == 0.0


# -- truncation ------------------------------------------------------------------------------------------


def test_max_steps_truncates_and_never_terminates():
    arena = Arena(max_steps=3)
    arena.reset()
    flags = [arena.step((100, 100))[2:4] for _ in range(4)]
    assert flags == [(False, False), (False, False), (False, True), (False, True)]
    arena.reset()
    assert [arena.step((0, 0))[3] for _ in range(3)] == [False, False, True]
    unlimited = Arena()
    unlimited.reset()
    assert not any(unlimited.step((0, 0))[3] for _ in range(50))


@pytest.mark.parametrize("bad", [0, -1, 2.5, True, "3"])
def test_bad_max_steps(bad):
    with pytest.raises(ValueError, match="max_steps"):
        Arena(max_steps=bad)


def test_the_default_camera_errs_by_about_a_pixel_and_is_seeded():
    exact = exact_camera().reset(options={"rover": (1.0, 1.0, 0.0), "box": (1.5, 1.0)})[0]
    a = Arena().reset(seed=5, options={"rover": (1.0, 1.0, 0.0), "box": (1.5, 1.0)})[0]
    b = Arena().reset(seed=5, options={"rover": (1.0, 1.0, 0.0), "box": (1.5, 1.0)})[0]
    assert a == b
    assert 0 < abs(a["green_distance"] - exact["green_distance"]) < 5


def test_a_refused_reset_changes_nothing():
    arena = Arena()
    arena.reset(seed=0)
    arena.step((100, 100))
    before = (arena.pose, arena.box_position, arena.steps, arena.observe())
    with pytest.raises(ValueError, match="box"):
        arena.reset(seed=1, options={"rover": (0.5, 0.5, 0.0), "box": (5.0, 5.0)})
    with pytest.raises(ValueError, match="rover must be 3 finite numbers"):
        arena.reset(options={"rover": (0.5, 0.5, float("nan"))})
    with pytest.raises(ValueError, match="exclude each other"):
        arena.reset(options={"box": (1.0, 1.0), "random_box": True})
    assert (arena.pose, arena.box_position, arena.steps, arena.observe()) == before


def test_numpy_numbers_are_wheel_commands():
    arena = Arena()
    arena.reset(seed=0)
    arena.step((np.int64(50), np.float32(50.0)))
    assert arena.command == (50.0, 50.0)
